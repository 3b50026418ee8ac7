//! Live flight end to end through the real crazyflie-lib, against virtual Crazyflies behind the
//! library's public `ConnectionTrait`: the handshake (protocol version, empty parameter and log
//! tables, one trajectory memory), memory writes into a 4096-byte array, and a recorder of
//! every packet. Run with `cargo test -p stlc-runtime --features crazyflie --test live`.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use async_trait::async_trait;
use crazyflie_lib::crazyflie_link::{Connection, ConnectionStatus, ConnectionTrait, Packet as LinkPacket};
use stlc_runtime::crazyflie::Packet;
use stlc_runtime::crazyflie::generic::{Meta, Setpoint};
use stlc_runtime::crazyflie::hl::HlCommand;
use stlc_runtime::crazyflie::script::{ScriptOptions, Via, script};
use stlc_runtime::live::{LiveDrone, LiveError, LiveOptions, connect_link, fly};
use stlc_runtime::mission::{Aabb, Motion};
use stlc_runtime::plan::{
    DronePlan, Mode, PiecePlan, Plan, PolynomialConvention, Robustness, SCHEMA, STLC_VERSION, Status, Units,
};
use stlc_runtime::trajectory::{InitialState, Piece};
use tokio::time::Instant;

#[derive(Default)]
struct Record {
    memory: Vec<u8>,
    /// Every packet the host sent, with its arrival time.
    packets: Vec<(Instant, Packet)>,
    closed: bool,
}

/// A Crazyflie that answers the connection handshake and memory writes, and records.
struct VirtualCrazyflie {
    record: Arc<Mutex<Record>>,
    to_host: flume::Sender<LinkPacket>,
    from_drone: flume::Receiver<LinkPacket>,
    closed: Arc<tokio::sync::Notify>,
}

impl VirtualCrazyflie {
    fn new() -> (Self, Arc<Mutex<Record>>) {
        let record = Arc::new(Mutex::new(Record {
            memory: vec![0; 4096],
            ..Record::default()
        }));
        let (to_host, from_drone) = flume::unbounded();
        let v = Self {
            record: record.clone(),
            to_host,
            from_drone,
            closed: Arc::new(tokio::sync::Notify::new()),
        };
        (v, record)
    }

    fn reply(&self, port: u8, channel: u8, data: Vec<u8>) {
        let _ = self.to_host.send(LinkPacket::new(port, channel, data));
    }
}

#[async_trait]
impl ConnectionTrait for VirtualCrazyflie {
    async fn wait_close(&self) -> String {
        self.closed.notified().await;
        "closed".into()
    }
    async fn close(&self) {
        self.record.lock().unwrap().closed = true;
        self.closed.notify_waiters();
    }
    async fn status(&self) -> ConnectionStatus {
        if self.record.lock().unwrap().closed {
            ConnectionStatus::Disconnected("closed".into())
        } else {
            ConnectionStatus::Connected
        }
    }
    async fn wait_disconnect(&self) {
        self.closed.notified().await;
    }
    async fn send_packet(&self, packet: LinkPacket) -> crazyflie_lib::crazyflie_link::error::Result<()> {
        let (port, channel, data) = (packet.get_port(), packet.get_channel(), packet.get_data().clone());
        let ours = Packet::new(port, channel, data.clone()).expect("the library sends valid packets");
        self.record.lock().unwrap().packets.push((Instant::now(), ours));
        match (port, channel, data.as_slice()) {
            (13, 1, [0, ..]) => self.reply(13, 1, vec![0, 12]),
            (2 | 5, 0, [3, ..]) => self.reply(port, 0, vec![3, 0, 0, 0, 0, 0, 0]),
            (5, 1, [5, ..]) => self.reply(5, 1, vec![5, 0, 0]),
            (4, 0, [1, ..]) => self.reply(4, 0, vec![1, 1]),
            (4, 0, [2, 0, ..]) => {
                let mut r = vec![2, 0, 0x12];
                r.extend(4096u32.to_le_bytes());
                r.extend([0; 8]);
                self.reply(4, 0, r);
            }
            (4, 2, [mem, a0, a1, a2, a3, bytes @ ..]) => {
                let addr = u32::from_le_bytes([*a0, *a1, *a2, *a3]) as usize;
                let status = if addr + bytes.len() <= 4096 {
                    self.record.lock().unwrap().memory[addr..addr + bytes.len()].copy_from_slice(bytes);
                    0
                } else {
                    5
                };
                self.reply(4, 2, vec![*mem, *a0, *a1, *a2, *a3, status]);
            }
            _ => {}
        }
        Ok(())
    }
    async fn recv_packet(&self) -> crazyflie_lib::crazyflie_link::error::Result<LinkPacket> {
        self.from_drone
            .recv_async()
            .await
            .map_err(crazyflie_lib::crazyflie_link::error::Error::from)
    }
    async fn link_statistics(&self) -> Option<crazyflie_lib::crazyflie_link::RadioLinkStatistics> {
        None
    }
}

/// Two drones, two 1-second free-velocity pieces each.
fn plan() -> Plan {
    let routes = [
        [[0.0, 0.0, 1.0], [0.4, 0.2, 1.1], [0.8, 0.5, 1.0]],
        [[-1.0, 0.0, 0.5], [-0.7, -0.3, 0.8], [-0.4, -0.4, 1.0]],
    ];
    let drones = routes
        .iter()
        .enumerate()
        .map(|(d, route)| {
            let mut state = InitialState::at_rest(route[0]);
            let (mut pieces, mut waypoints, mut velocities) = (Vec::new(), vec![route[0]], vec![[0.0; 3]]);
            for p in &route[1..] {
                let piece = Piece::segment(Motion::FreeVelocity, &state, *p, 1.0);
                state = piece.end_state();
                waypoints.push(state.pos);
                velocities.push(state.vel);
                pieces.push(PiecePlan::from_piece(&piece));
            }
            DronePlan {
                name: format!("drones[{d}]"),
                vmax: [1.0; 3],
                amax: [2.0; 3],
                speed: None,
                accel: None,
                altitude: None,
                start: route[0],
                start_velocity: [0.0; 3],
                waypoints,
                velocities,
                pieces,
                min_slack: 0.1,
            }
        })
        .collect();
    Plan {
        schema: SCHEMA,
        stlc_version: STLC_VERSION.into(),
        mission: "live_test".into(),
        mission_hash: None,
        mission_file: None,
        params: serde_json::Value::Null,
        mode: Mode::Robust,
        motion: Motion::FreeVelocity,
        waypoint_period: 1.0,
        sample_period: 0.05,
        horizon: 2.0,
        units: Units::default(),
        polynomial: PolynomialConvention::default(),
        world: Aabb {
            lo: [-2.0, -2.0, 0.0],
            hi: [2.0, 2.0, 2.0],
        },
        drones,
        guarantee: Default::default(),
        robustness: Robustness {
            smooth: 0.1,
            sampled: 0.1,
            strict: 0.1,
            satisfied: true,
            certified: true,
            threshold: 0.0,
            k: 10.0,
            continuous_lower_bound: None,
        },
        objective: None,
        solve_time_s: 0.0,
        iterations: 0,
        status: Status::Converged,
        start_index: 0,
        starts: 1,
        retries: 0,
        reason: None,
        verified: None,
        verification: None,
        unreachable: None,
        decision: Vec::new(),
    }
}

fn fast() -> ScriptOptions {
    ScriptOptions {
        takeoff_duration: 0.3,
        goto_duration: 0.3,
        hover: 0.1,
        land_duration: 0.3,
        ..ScriptOptions::default()
    }
}

async fn fleet(n: usize) -> (Vec<LiveDrone>, Vec<Arc<Mutex<Record>>>) {
    let mut drones = Vec::new();
    let mut records = Vec::new();
    for index in 0..n {
        let (v, record) = VirtualCrazyflie::new();
        let cf = connect_link(
            &format!("drones[{index}]"),
            Connection::new(Box::new(v)),
            Duration::from_secs(10),
        )
        .await
        .expect("the library connects to the virtual Crazyflie");
        drones.push(LiveDrone {
            index,
            cf: Arc::new(cf),
        });
        records.push(record);
    }
    (drones, records)
}

/// The packets after the handshake: high-level and generic commander only.
fn commands(record: &Mutex<Record>) -> Vec<(Instant, Packet)> {
    record
        .lock()
        .unwrap()
        .packets
        .iter()
        .filter(|(_, p)| p.port == 7 || p.port == 8)
        .cloned()
        .collect()
}

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap()
}

#[test]
fn flies_onboard_through_the_library() {
    runtime().block_on(async {
        let plan = plan();
        let (drones, records) = fleet(2).await;
        let options = LiveOptions {
            via: Via::Hl,
            script: fast(),
            ..LiveOptions::default()
        };
        let report = tokio::time::timeout(
            Duration::from_secs(30),
            fly(&plan, &drones, &options, std::future::pending()),
        )
        .await
        .expect("the flight ends")
        .expect("the flight succeeds");
        assert_eq!(report.drones.len(), 2);
        for (d, record) in records.iter().enumerate() {
            let s = script(&plan, d, Via::Hl, &fast()).unwrap();
            let image = s.image().unwrap();
            assert_eq!(
                &record.lock().unwrap().memory[..image.bytes.len()],
                &image.bytes[..],
                "the upload landed"
            );
            // What the library sent is what our encoders produce, in order.
            let sent: Vec<Packet> = commands(record).into_iter().map(|(_, p)| p).collect();
            let ours: Vec<Packet> = s.steps.iter().filter_map(|st| st.packet.clone()).collect();
            assert_eq!(sent, ours);
            let names: Vec<_> = sent.iter().map(|p| HlCommand::decode(p).unwrap().name()).collect();
            assert_eq!(
                names,
                [
                    "define_trajectory",
                    "takeoff",
                    "go_to",
                    "start_trajectory",
                    "land",
                    "stop"
                ]
            );
            // START at mission time 0 on the shared clock, LAND at its end.
            let times: Vec<Instant> = commands(record).iter().map(|(t, _)| *t).collect();
            let start_to_land = (times[4] - times[3]).as_secs_f64();
            assert!((start_to_land - plan.horizon).abs() < 0.15, "{start_to_land}");
        }
        let (t0, t1) = (commands(&records[0])[3].0, commands(&records[1])[3].0);
        let skew = if t0 > t1 { t0 - t1 } else { t1 - t0 };
        assert!(
            skew < Duration::from_millis(100),
            "both drones start together ({skew:?})"
        );
    });
}

#[test]
fn streams_at_the_send_time_and_hands_back_to_land() {
    runtime().block_on(async {
        let plan = plan();
        let (drones, records) = fleet(2).await;
        let options = LiveOptions {
            via: Via::Stream,
            script: fast(),
            ..LiveOptions::default()
        };
        let report = tokio::time::timeout(
            Duration::from_secs(30),
            fly(&plan, &drones, &options, std::future::pending()),
        )
        .await
        .expect("the flight ends")
        .expect("the flight succeeds");
        for (d, record) in records.iter().enumerate() {
            let sent = commands(record);
            let setpoints: Vec<&(Instant, Packet)> =
                sent.iter().filter(|(_, p)| p.port == 7 && p.channel == 0).collect();
            assert!(
                (38..=44).contains(&setpoints.len()),
                "{} setpoints at 20 Hz over 2 s",
                setpoints.len()
            );
            assert_eq!(report.drones[d].2, setpoints.len());
            let mut max_gap = 0.0f64;
            for w in setpoints.windows(2) {
                max_gap = max_gap.max((w[1].0 - w[0].0).as_secs_f64());
            }
            assert!(max_gap < 0.5, "gap {max_gap} s");
            // Every setpoint is a 29-byte full state near the plan at its send time.
            let traj = plan.drones[d].trajectory().unwrap();
            let first = setpoints[0].0;
            for (t, p) in &setpoints {
                let Setpoint::FullState { pos, .. } = Setpoint::decode(p).unwrap() else {
                    panic!("not a full state")
                };
                let want = traj.eval(((*t - first).as_secs_f64()).min(plan.horizon)).unwrap().pos;
                for a in 0..3 {
                    assert!((pos[a] - want[a]).abs() < 0.03, "{:?} vs {:?}", pos, want);
                }
            }
            // After the stream: notify-stop, then LAND, then STOP.
            let after: Vec<&Packet> = sent
                .iter()
                .skip_while(|(_, p)| !(p.port == 7 && p.channel == 1))
                .map(|(_, p)| p)
                .collect();
            assert!(matches!(Meta::decode(after[0]), Ok(Meta::NotifySetpointStop { .. })));
            assert!(matches!(HlCommand::decode(after[1]), Ok(HlCommand::Land { .. })));
            assert!(matches!(HlCommand::decode(after[2]), Ok(HlCommand::Stop { .. })));
            assert_eq!(after.len(), 3);
        }
    });
}

#[test]
fn an_abort_lands_every_drone() {
    runtime().block_on(async {
        let plan = plan();
        let (drones, records) = fleet(2).await;
        let options = LiveOptions {
            via: Via::Stream,
            script: fast(),
            ..LiveOptions::default()
        };
        // The CLI passes Ctrl-C here; this abort fires in the middle of the stream.
        let abort = tokio::time::sleep(Duration::from_millis(1500));
        let r = tokio::time::timeout(Duration::from_secs(30), fly(&plan, &drones, &options, abort))
            .await
            .expect("the landing ends");
        assert!(matches!(r, Err(LiveError::Aborted)), "{r:?}");
        for record in &records {
            let sent = commands(record);
            let setpoints = sent.iter().filter(|(_, p)| p.port == 7 && p.channel == 0).count();
            assert!(
                setpoints > 5 && setpoints < 30,
                "aborted mid-stream after {setpoints} setpoints"
            );
            let tail: Vec<&Packet> = sent[sent.len() - 3..].iter().map(|(_, p)| p).collect();
            assert!(matches!(Meta::decode(tail[0]), Ok(Meta::NotifySetpointStop { .. })));
            assert!(matches!(HlCommand::decode(tail[1]), Ok(HlCommand::Land { height, .. }) if height == 0.0));
            assert!(matches!(HlCommand::decode(tail[2]), Ok(HlCommand::Stop { .. })));
        }
    });
}

/// crazyflie-lib's full-state packing against ours, random inputs: it truncates toward zero
/// where we round, so quantised fields agree within one count.
#[test]
fn full_state_matches_crazyflie_lib() {
    runtime().block_on(async {
        let (drones, records) = fleet(1).await;
        let cf = &drones[0].cf;
        let mut s = 0x5eedu64;
        let mut next = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0
        };
        let mut ours = Vec::new();
        for _ in 0..300 {
            let v3 = |k: f64, n: &mut dyn FnMut() -> f64| [n() * k, n() * k, n() * k];
            let (pos, vel, acc, rates) = (
                v3(30.0, &mut next),
                v3(10.0, &mut next),
                v3(20.0, &mut next),
                v3(10.0, &mut next),
            );
            let q = [next(), next(), next(), next()];
            let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
            let quat = q.map(|c| c / n);
            let f = |v: [f64; 3]| v.map(|c| c as f32);
            cf.commander
                .setpoint_full_state(f(pos), f(vel), f(acc), quat.map(|c| c as f32), f(rates))
                .await
                .unwrap();
            // Ours from the same f32 values the library saw.
            let g = |v: [f64; 3]| f(v).map(f64::from);
            ours.push(
                Setpoint::FullState {
                    pos: g(pos),
                    vel: g(vel),
                    acc: g(acc),
                    quat: quat.map(|c| f64::from(c as f32)),
                    rates: g(rates),
                }
                .encode()
                .unwrap(),
            );
        }
        tokio::time::sleep(Duration::from_millis(300)).await;
        let sent: Vec<Packet> = commands(&records[0]).into_iter().map(|(_, p)| p).collect();
        assert_eq!(sent.len(), ours.len());
        for (lib, our) in sent.iter().zip(&ours) {
            assert_eq!((lib.header(), lib.payload.len()), (our.header(), 29));
            for i in (1..19).chain(23..29).step_by(2) {
                let a = i16::from_le_bytes([lib.payload[i], lib.payload[i + 1]]);
                let b = i16::from_le_bytes([our.payload[i], our.payload[i + 1]]);
                assert!((i32::from(a) - i32::from(b)).abs() <= 1, "field at {i}: {a} vs {b}");
            }
            let qa = u32::from_le_bytes(lib.payload[19..23].try_into().unwrap());
            let qb = u32::from_le_bytes(our.payload[19..23].try_into().unwrap());
            assert_eq!(qa >> 30, qb >> 30, "same largest component");
            for k in 0..3 {
                let (fa, fb) = ((qa >> (10 * k)) & 0x3ff, (qb >> (10 * k)) & 0x3ff);
                let mag = |f: u32| i32::try_from(f & 0x1ff).unwrap();
                assert!(
                    (mag(fa) - mag(fb)).abs() <= 1 || mag(fa) + mag(fb) <= 1,
                    "quaternion field {k}"
                );
            }
        }
    });
}
