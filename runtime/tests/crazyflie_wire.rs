//! The Crazyflie wire encoders: golden bytes from the reference payloads (produced by cflib
//! 0.1.34 and crazyflie-lib 0.8.2, decoded by the firmware), exact lengths, firmware limits,
//! decode(encode(x)) = x within the quantisation, and a cross-check against crazyflie-lib's
//! own packing.

use proptest::prelude::*;
use stlc_runtime::crazyflie::generic::{Meta, Setpoint, compress_quaternion, decompress_quaternion};
use stlc_runtime::crazyflie::hl::{HlCommand, TrajectoryKind};
use stlc_runtime::crazyflie::memory::{
    MemoryWrite, TrajectoryImage, bezier_control_points, decode_compressed, decode_raw,
};
use stlc_runtime::crazyflie::{Firmware, Packet, WireError, from_hex, to_hex};
use stlc_runtime::mission::Motion;
use stlc_runtime::trajectory::{InitialState, Piece};

fn hex(s: &str) -> Vec<u8> {
    from_hex(&s.replace(' ', "")).unwrap()
}

fn hl(c: HlCommand) -> Packet {
    c.encode(Firmware::Current).unwrap()
}

#[test]
fn golden_generic_commander_payloads() {
    let p = Setpoint::Position {
        pos: [1.0, -2.0, 0.5],
        yaw_deg: 45.0,
    }
    .encode()
    .unwrap();
    assert_eq!(p.payload, hex("07 0000803f 000000c0 0000003f 00003442"));
    assert_eq!((p.header(), p.payload.len()), (0x70, 17));

    let yaw = 0.5f64;
    let full = Setpoint::FullState {
        pos: [1.0, 2.0, 0.5],
        vel: [0.1, -0.2, 0.3],
        acc: [0.0, 0.0, 9.0],
        quat: [0.0, 0.0, (yaw / 2.0).sin(), (yaw / 2.0).cos()],
        rates: [0.0; 3],
    };
    let p = full.encode().unwrap();
    assert_eq!(
        p.payload,
        hex("06 e803 d007 f401 6400 38ff 2c01 0000 0000 2823 b30000c0 0000 0000 0000")
    );
    assert_eq!(p.payload.len(), 29);
    let Setpoint::FullState { pos, vel, acc, .. } = full.clone() else {
        unreachable!()
    };
    let identity = Setpoint::FullState {
        pos,
        vel,
        acc,
        quat: [0.0, 0.0, 0.0, 1.0],
        rates: [0.0; 3],
    }
    .encode()
    .unwrap();
    assert_eq!(identity.payload[19..23], hex("000000c0")[..]);
    assert_eq!(compress_quaternion([0.0, 0.0, 0.0, 1.0]).unwrap(), 0xC000_0000);

    assert_eq!(Setpoint::Stop.encode().unwrap().payload, hex("00"));
    let n = Meta::NotifySetpointStop { remain_valid_ms: 0 }.encode().unwrap();
    assert_eq!((n.header(), n.payload.clone()), (0x71, hex("00 00000000")));
}

#[test]
fn golden_high_level_payloads() {
    let p = hl(HlCommand::Takeoff {
        group_mask: 0,
        height: 0.5,
        yaw: None,
        duration: 2.0,
    });
    assert_eq!(p.payload, hex("07 00 0000003f 00000000 01 00000040"));
    assert_eq!((p.header(), p.payload.len()), (0x80, 15));
    let p = hl(HlCommand::GoTo {
        group_mask: 0,
        relative: false,
        linear: false,
        pos: [1.0, 2.0, 0.5],
        yaw: 0.0,
        duration: 3.0,
    });
    assert_eq!(
        p.payload,
        hex("0c 00 00 00 0000803f 00000040 0000003f 00000000 00004040")
    );
    assert_eq!(p.payload.len(), 24);
    let p = hl(HlCommand::DefineTrajectory {
        id: 1,
        kind: TrajectoryKind::Raw,
        offset: 0,
        pieces: 6,
    });
    assert_eq!(p.payload, hex("06 01 01 00 00000000 06"));
    let p = hl(HlCommand::StartTrajectory {
        group_mask: 0,
        relative_position: true,
        relative_yaw: false,
        reversed: false,
        id: 1,
        timescale: 1.0,
    });
    assert_eq!(p.payload, hex("0d 00 01 00 00 01 0000803f"));
    assert_eq!(p.payload.len(), 10);
    assert_eq!(hl(HlCommand::Stop { group_mask: 0 }).payload, hex("03 00"));
    // LAND_2 has take-off's layout with command 8.
    let land = hl(HlCommand::Land {
        group_mask: 0,
        height: 0.0,
        yaw: Some(0.0),
        duration: 2.0,
    });
    assert_eq!(land.payload, hex("08 00 00000000 00000000 00 00000040"));
}

#[test]
fn golden_memory_write_and_raw_piece_layout() {
    let w = MemoryWrite {
        mem_id: 0,
        addr: 24,
        data: (0..24).collect(),
    }
    .encode()
    .unwrap();
    assert_eq!(w.header(), 0x42);
    assert_eq!(w.payload[..5], hex("00 18000000")[..]);
    assert_eq!(w.payload.len(), 29);
    let piece = Piece {
        duration: 1.0,
        coeffs: [
            [1.0, 2.0, 0.0, 0.0, 0.0, 0.5],
            [0.0; 6],
            [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ],
    };
    let image = TrajectoryImage::raw(&[piece], 0).unwrap();
    assert_eq!(image.bytes.len(), 132);
    assert_eq!(image.bytes[0..8], hex("0000803f 00000040")[..]);
    assert_eq!(image.bytes[20..24], hex("0000003f")[..]);
    assert_eq!(image.bytes[24..32], [0; 8]);
    assert_eq!(image.bytes[64..68], hex("000080bf")[..]);
    assert_eq!(image.bytes[96..128], [0; 32]);
    assert_eq!(image.bytes[128..132], hex("0000803f")[..]);
    let chunks = MemoryWrite::chunks(3, 100, &image.bytes).unwrap();
    assert_eq!(chunks.len(), 6);
    assert_eq!((chunks[5].addr, chunks[5].data.len()), (220, 12));
}

#[test]
fn headers_with_link_bits_decode() {
    let p = Packet::from_bytes(&hex("7c 07 0000803f 000000c0 0000003f 00003442")).unwrap();
    assert_eq!((p.port, p.channel), (7, 0));
    assert!(matches!(Setpoint::decode(&p), Ok(Setpoint::Position { .. })));
    let p = Packet::from_bytes(&hex("8c 03 00")).unwrap();
    assert_eq!(HlCommand::decode(&p).unwrap(), HlCommand::Stop { group_mask: 0 });
    assert_eq!(
        Packet::from_bytes(&[0x70; 32]),
        Err(WireError::PayloadTooLong { len: 31 })
    );
}

#[test]
fn ranges_lengths_and_firmware_limits_are_errors() {
    let full = |p: f64| Setpoint::FullState {
        pos: [p, 0.0, 0.0],
        vel: [0.0; 3],
        acc: [0.0; 3],
        quat: [0.0, 0.0, 0.0, 1.0],
        rates: [0.0; 3],
    };
    assert!(full(32.767).encode().is_ok());
    assert!(matches!(full(32.768).encode(), Err(WireError::Range { .. })));
    assert!(matches!(full(f64::NAN).encode(), Err(WireError::NotFinite { .. })));
    // A truncated full state would trip the firmware's length assert: the decoder refuses it.
    let mut p = full(1.0).encode().unwrap();
    p.payload.pop();
    assert!(matches!(
        Setpoint::decode(&p),
        Err(WireError::Length { expected: 29, .. })
    ));
    let mut n = Meta::NotifySetpointStop { remain_valid_ms: 0 }.encode().unwrap();
    n.payload.push(0);
    assert!(Meta::decode(&n).is_err());

    let start = |id| HlCommand::StartTrajectory {
        group_mask: 0,
        relative_position: false,
        relative_yaw: false,
        reversed: false,
        id,
        timescale: 1.0,
    };
    assert!(start(30).encode(Firmware::Current).is_ok());
    assert_eq!(
        start(31).encode(Firmware::Current),
        Err(WireError::TrajectoryId { id: 31, limit: 31 })
    );
    assert_eq!(
        start(10).encode(Firmware::Before2024_10),
        Err(WireError::TrajectoryId { id: 10, limit: 10 })
    );
    let define = |offset, pieces| {
        HlCommand::DefineTrajectory {
            id: 0,
            kind: TrajectoryKind::Raw,
            offset,
            pieces,
        }
        .encode(Firmware::Current)
    };
    assert!(define(4, 31).is_ok(), "4 + 132·31 = 4096");
    assert!(define(8, 31).is_err(), "8 + 132·31 = 4100 > 4096");
    assert!(define(2, 1).is_err(), "raw offsets are 4-byte aligned");
    let takeoff = |d| {
        HlCommand::Takeoff {
            group_mask: 0,
            height: 1.0,
            yaw: None,
            duration: d,
        }
        .encode(Firmware::Current)
    };
    assert!(takeoff(0.0).is_err() && takeoff(f32::NAN).is_err() && takeoff(1.0).is_ok());
    let mut short = hl(HlCommand::Stop { group_mask: 0 });
    short.payload.push(0);
    assert!(HlCommand::decode(&short).is_err());
    assert!(
        MemoryWrite {
            mem_id: 0,
            addr: 0,
            data: vec![0; 26]
        }
        .encode()
        .is_err()
    );
}

/// A free-velocity trajectory through pseudo-random waypoints (deterministic).
fn pieces(n: usize, seed: u64) -> Vec<Piece> {
    let mut s = seed;
    let mut next = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut state = InitialState::at_rest([0.3, -0.2, 1.0]);
    (0..n)
        .map(|_| {
            let end = std::array::from_fn(|a| state.pos[a] + 0.6 * next() + 0.2 * state.vel[a]);
            let p = Piece::segment(Motion::FreeVelocity, &state, end, 1.0);
            state = p.end_state();
            p
        })
        .collect()
}

#[test]
fn images_fit_raw_then_compressed_then_not_at_all() {
    let raw = TrajectoryImage::fit(&pieces(31, 1), 0).unwrap();
    assert_eq!((raw.kind, raw.bytes.len()), (TrajectoryKind::Raw, 4092));
    let c = TrajectoryImage::fit(&pieces(32, 1), 0).unwrap();
    assert_eq!(c.kind, TrajectoryKind::Compressed);
    // Start block, 45 bytes per moving piece, the terminator.
    assert_eq!(c.bytes.len(), 8 + 45 * 32 + 3);
    assert_eq!(c.bytes[c.bytes.len() - 3..], [0, 0, 0]);
    assert!(TrajectoryImage::fit(&pieces(90, 1), 0).is_ok());
    match TrajectoryImage::fit(&pieces(91, 1), 0) {
        Err(WireError::DoesNotFit {
            pieces: 91,
            raw_bytes: 12012,
            compressed_bytes,
            ..
        }) => assert_eq!(compressed_bytes, 8 + 45 * 91 + 3),
        other => panic!("{other:?}"),
    }
    // A hovering piece compresses to its 3-byte header.
    let hover = Piece::segment(Motion::StopAndGo, &InitialState::at_rest([1.0; 3]), [1.0; 3], 1.0);
    let c = TrajectoryImage::compressed(&[hover], 0).unwrap();
    assert_eq!(c.bytes.len(), 8 + 3 + 3);
}

// --- The firmware's evaluation rules, re-implemented from the reference for the replay. ---

/// `piecewise_eval` of raw pieces at time `t` (f32, Horner from c₇ down), after the end the
/// last point is held.
fn firmware_raw_eval(pieces: &[stlc_runtime::crazyflie::memory::RawPiece], t: f32) -> [f32; 3] {
    let mut t = t;
    let mut i = 0;
    while i < pieces.len() - 1 && t > pieces[i].duration {
        t -= pieces[i].duration;
        i += 1;
    }
    let t = t.min(pieces[i].duration);
    std::array::from_fn(|a| pieces[i].coeffs[a].iter().rev().fold(0.0f32, |acc, c| acc * t + c))
}

/// Compressed decoding: each piece's Bézier starts from the previous piece's last point; a
/// constant axis stays there. Evaluated by de Casteljau in f32.
fn firmware_compressed_eval(c: &stlc_runtime::crazyflie::memory::CompressedTrajectory, t: f32) -> [f32; 3] {
    let mut start = [c.start[0] as f32, c.start[1] as f32, c.start[2] as f32];
    let mut t = t;
    for (k, piece) in c.pieces.iter().enumerate() {
        let d = f32::from(piece.duration_ms) / 1000.0;
        let last = k + 1 == c.pieces.len();
        let mut ctrl: [Vec<f32>; 3] = Default::default();
        for a in 0..3 {
            ctrl[a] = std::iter::once(start[a])
                .chain(piece.points[a].iter().map(|v| *v as f32))
                .collect();
        }
        if t <= d || last {
            let s = (t / d).min(1.0);
            return std::array::from_fn(|a| {
                let mut b = ctrl[a].clone();
                for r in 1..b.len() {
                    for i in 0..b.len() - r {
                        b[i] = b[i] * (1.0 - s) + b[i + 1] * s;
                    }
                }
                b[0]
            });
        }
        t -= d;
        for a in 0..3 {
            start[a] = *ctrl[a].last().unwrap();
        }
    }
    start
}

fn plan_eval(pieces: &[Piece], t: f64) -> [f64; 3] {
    let traj = stlc_runtime::trajectory::Trajectory::new(pieces.to_vec()).unwrap();
    traj.eval(t).unwrap().pos
}

#[test]
fn replayed_images_reproduce_the_plan() {
    for seed in 1..6 {
        let ps = pieces(20, seed);
        let raw = TrajectoryImage::raw(&ps, 0).unwrap();
        let decoded = decode_raw(&raw.bytes).unwrap();
        let compressed = TrajectoryImage::compressed(&ps, 0).unwrap();
        let cdec = decode_compressed(&compressed.bytes).unwrap();
        assert_eq!(cdec.pieces.len(), 20);
        let (mut raw_err, mut c_err) = (0.0f64, 0.0f64);
        for i in 0..=400 {
            let t = i as f64 * 0.05;
            let want = plan_eval(&ps, t);
            let r = firmware_raw_eval(&decoded, t as f32);
            let c = firmware_compressed_eval(&cdec, t as f32);
            for a in 0..3 {
                raw_err = raw_err.max((f64::from(r[a]) - want[a]).abs());
                c_err = c_err.max((f64::from(c[a]) - want[a]).abs());
            }
        }
        assert!(raw_err < 1e-5, "raw replay error {raw_err} m (seed {seed})");
        assert!(c_err < 1.5e-3, "compressed replay error {c_err} m (seed {seed})");
    }
}

#[test]
fn bezier_elevation_is_exact() {
    let c = [0.3, -1.0, 0.0, 2.0, -1.5, 0.4];
    let d = 1.3;
    let b = bezier_control_points(&c, d);
    for i in 0..=10 {
        let s = i as f64 / 10.0;
        let mono: f64 = (0..6).map(|j| c[j] * (s * d).powi(j as i32)).sum();
        let bern: f64 = (0..8)
            .map(|k| {
                let binom = (0..k).fold(1.0, |acc, i| acc * (7 - i) as f64 / (i + 1) as f64);
                binom * s.powi(k as i32) * (1.0 - s).powi(7 - k as i32) * b[k]
            })
            .sum();
        assert!((mono - bern).abs() < 1e-12);
    }
}

fn coord() -> impl Strategy<Value = f64> {
    -30.0f64..30.0
}

fn unit_quaternion() -> impl Strategy<Value = [f64; 4]> {
    prop::array::uniform4(-1.0f64..1.0).prop_filter("non-zero", |q| q.iter().map(|c| c * c).sum::<f64>() > 1e-3)
}

proptest! {
    #[test]
    fn full_state_round_trips(pos in prop::array::uniform3(coord()), vel in prop::array::uniform3(coord()),
                              acc in prop::array::uniform3(coord()), q in unit_quaternion(),
                              rates in prop::array::uniform3(-30.0f64..30.0)) {
        let sp = Setpoint::FullState { pos, vel, acc, quat: q, rates };
        let p = sp.encode().unwrap();
        prop_assert_eq!(p.payload.len(), 29);
        let Setpoint::FullState { pos: p2, vel: v2, acc: a2, quat: q2, rates: r2 } = Setpoint::decode(&p).unwrap() else {
            panic!("decoded another setpoint");
        };
        for (x, y) in pos.iter().chain(&vel).chain(&acc).chain(&rates).zip(p2.iter().chain(&v2).chain(&a2).chain(&r2)) {
            prop_assert!((x - y).abs() <= 0.5e-3 + 1e-12);
        }
        // The same rotation: q and −q are equal; 9-bit fields give about 1.4e-3 per component.
        let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        let dot: f64 = q.iter().zip(&q2).map(|(a, b)| a / n * b).sum();
        prop_assert!(dot.abs() > 1.0 - 1e-5, "dot {}", dot);
    }

    #[test]
    fn position_and_hl_round_trip(x in -100.0f32..100.0, y in -100.0f32..100.0, z in 0.0f32..10.0, yaw in -180.0f32..180.0,
                                  d in 0.01f32..60.0, mask in 0u8..=255, flags in 0u8..8, id in 0u8..31) {
        let sp = Setpoint::Position { pos: [x, y, z], yaw_deg: yaw };
        prop_assert_eq!(Setpoint::decode(&sp.encode().unwrap()).unwrap(), sp);
        let commands = [
            HlCommand::Takeoff { group_mask: mask, height: z, yaw: (flags & 1 == 0).then_some(yaw), duration: d },
            HlCommand::Land { group_mask: mask, height: z, yaw: (flags & 2 == 0).then_some(yaw), duration: d },
            HlCommand::GoTo { group_mask: mask, relative: flags & 1 == 1, linear: flags & 2 == 2, pos: [x, y, z], yaw, duration: d },
            HlCommand::StartTrajectory { group_mask: mask, relative_position: flags & 1 == 1, relative_yaw: flags & 2 == 2,
                                         reversed: flags & 4 == 4, id, timescale: d },
            HlCommand::DefineTrajectory { id, kind: TrajectoryKind::Compressed, offset: u32::from(mask) * 8, pieces: flags },
            HlCommand::Stop { group_mask: mask },
        ];
        for c in commands {
            let p = c.encode(Firmware::Current).unwrap();
            prop_assert_eq!(HlCommand::decode(&Packet::from_bytes(&p.to_bytes()).unwrap()).unwrap(), c);
        }
    }

    #[test]
    fn quaternion_compression_is_within_its_quantum(q in unit_quaternion()) {
        let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        let largest = (0..4).max_by(|&a, &b| q[a].abs().total_cmp(&q[b].abs())).unwrap();
        let s = q[largest].signum() / n;
        let back = decompress_quaternion(compress_quaternion(q).unwrap());
        for i in 0..4 {
            // Half a 9-bit count for the three sent components; the largest is recomputed from
            // them (it is at least 1/2, so its error is at most about three times theirs).
            let bound = if i == largest { 3e-3 } else { 0.5 / 511.0 / std::f64::consts::SQRT_2 + 1e-9 };
            prop_assert!((back[i] - s * q[i]).abs() <= bound, "component {}: {} vs {}", i, back[i], s * q[i]);
        }
    }

    #[test]
    fn memory_writes_round_trip(mem in 0u8..16, addr in 0u32..4096, data in prop::collection::vec(any::<u8>(), 1..=25)) {
        let w = MemoryWrite { mem_id: mem, addr, data };
        prop_assert_eq!(MemoryWrite::decode(&w.encode().unwrap()).unwrap(), w);
    }
}

// --- Cross-check with crazyflie-lib's own packing. ---

fn library_hl<F, Fut>(f: F) -> Vec<u8>
where
    F: FnOnce(crazyflie_lib::subsystems::high_level_commander::HighLevelCommander) -> Fut,
    Fut: std::future::Future<Output = crazyflie_lib::Result<()>>,
{
    let (tx, rx) = flume::unbounded();
    let hl = crazyflie_lib::subsystems::high_level_commander::HighLevelCommander::new(tx);
    tokio::runtime::Builder::new_current_thread()
        .build()
        .unwrap()
        .block_on(f(hl))
        .unwrap();
    let p = rx.try_recv().unwrap();
    assert_eq!((p.get_port(), p.get_channel()), (8, 0));
    p.get_data().clone()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn high_level_matches_crazyflie_lib(x in -10.0f32..10.0, y in -10.0f32..10.0, z in 0.0f32..3.0, yaw in -3.0f32..3.0,
                                        d in 0.1f32..20.0, mask in 0u8..=255, flags in 0u8..8, id in 0u8..31, pieces in 1u8..31) {
        let ours = |c: HlCommand| c.encode(Firmware::Current).unwrap().payload;
        let yaw_opt = (flags & 1 == 0).then_some(yaw);
        prop_assert_eq!(
            ours(HlCommand::Takeoff { group_mask: mask, height: z, yaw: yaw_opt, duration: d }),
            library_hl(|hl| async move { hl.take_off(z, yaw_opt, d, Some(mask)).await })
        );
        prop_assert_eq!(
            ours(HlCommand::Land { group_mask: mask, height: z, yaw: yaw_opt, duration: d }),
            library_hl(|hl| async move { hl.land(z, yaw_opt, d, Some(mask)).await })
        );
        let (rel, lin) = (flags & 2 == 2, flags & 4 == 4);
        prop_assert_eq!(
            ours(HlCommand::GoTo { group_mask: mask, relative: rel, linear: lin, pos: [x, y, z], yaw, duration: d }),
            library_hl(|hl| async move { hl.go_to(x, y, z, yaw, d, rel, lin, Some(mask)).await })
        );
        prop_assert_eq!(
            ours(HlCommand::StartTrajectory { group_mask: mask, relative_position: rel, relative_yaw: lin,
                                              reversed: flags & 1 == 1, id, timescale: d }),
            library_hl(|hl| async move { hl.start_trajectory(id, d, rel, lin, flags & 1 == 1, Some(mask)).await })
        );
        let offset = 4 * u32::from(flags);
        prop_assert_eq!(
            ours(HlCommand::DefineTrajectory { id, kind: TrajectoryKind::Raw, offset, pieces }),
            library_hl(|hl| async move { hl.define_trajectory(id, offset, pieces, None).await })
        );
        prop_assert_eq!(
            ours(HlCommand::Stop { group_mask: mask }),
            library_hl(|hl| async move { hl.stop(Some(mask)).await })
        );
    }

    #[test]
    fn memory_images_match_crazyflie_lib(seed in 0u64..1000, n in 1usize..12) {
        use crazyflie_lib::subsystems::memory::{CompressedSegment, CompressedStart, Poly, Poly4D};
        let ps = pieces(n, seed);
        // Raw: byte for byte.
        let lib: Vec<u8> = ps.iter().flat_map(|p| {
            let axis = |a: usize| Poly::from_slice(&p.coeffs[a].map(|c| c as f32));
            Poly4D::new(p.duration as f32, axis(0), axis(1), axis(2), Poly::default()).pack()
        }).collect();
        prop_assert_eq!(TrajectoryImage::raw(&ps, 0).unwrap().bytes, lib);
        // Compressed: the library truncates control points where we round, and writes no
        // terminator; compare field by field within one count.
        let ours = TrajectoryImage::compressed(&ps, 0).unwrap().bytes;
        let s = ps[0].coeffs;
        let mut lib = CompressedStart::new(s[0][0] as f32, s[1][0] as f32, s[2][0] as f32, 0.0).pack().unwrap();
        // Where our image keeps an axis constant (it moves less than half a millimetre), the
        // library gets no points for it either.
        let decoded = decode_compressed(&ours).unwrap();
        for (p, d) in ps.iter().zip(&decoded.pieces) {
            let points = |a: usize| if d.points[a].is_empty() { vec![] } else {
                bezier_control_points(&p.coeffs[a], p.duration)[1..].iter().map(|v| *v as f32).collect()
            };
            lib.extend(CompressedSegment::new(p.duration as f32, points(0), points(1), points(2), vec![]).unwrap().pack().unwrap());
        }
        prop_assert_eq!(ours.len(), lib.len() + 3);
        prop_assert_eq!(&ours[ours.len() - 3..], &[0u8, 0, 0][..]);
        // Walk both: format byte and duration exact, int16 fields within one count.
        let mut at = 8;
        for i in (0..8).step_by(2) {
            let (a, b) = (i16::from_le_bytes([ours[i], ours[i + 1]]), i16::from_le_bytes([lib[i], lib[i + 1]]));
            prop_assert!((a - b).abs() <= 1);
        }
        while at < lib.len() {
            prop_assert_eq!(ours[at], lib[at]);
            prop_assert_eq!(&ours[at + 1..at + 3], &lib[at + 1..at + 3]);
            let fields: usize = (0..4).map(|a| [0, 1, 3, 7][usize::from((lib[at] >> (2 * a)) & 3)]).sum();
            at += 3;
            for _ in 0..fields {
                let a = i16::from_le_bytes([ours[at], ours[at + 1]]);
                let b = i16::from_le_bytes([lib[at], lib[at + 1]]);
                prop_assert!((i32::from(a) - i32::from(b)).abs() <= 1, "{} vs {}", a, b);
                at += 2;
            }
        }
    }
}

#[test]
fn hex_round_trips() {
    assert_eq!(to_hex(&[0, 0xab, 0x7f]), "00ab7f");
    assert_eq!(from_hex("00AB7f").unwrap(), vec![0, 0xab, 0x7f]);
    assert!(from_hex("abc").is_err() && from_hex("zz").is_err());
}
