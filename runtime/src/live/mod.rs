//! Live flight through crazyflie-lib (feature `crazyflie`): the flight scripts of
//! [`crate::crazyflie::script`] sent to real drones.
//!
//! Every drone gets its script on one shared clock, started once every drone is connected
//! and (for `hl`) has its trajectory uploaded, so mission time 0 is the same instant for the
//! fleet. `hl` sends the upload (through the library's raw memory access, so our image with
//! its compressed terminator is what lands), the define, take-off, go-to, start, land and
//! stop at their script times. `stream` sends the same take-off and go-to, then full-state
//! setpoints on a `tokio` interval with `MissedTickBehavior::Skip`, each evaluated at the
//! *actual* send time, then notify-setpoint-stop and land in the same burst.
//!
//! Every await has a timeout ([`LiveOptions::timeout`]). When anything fails — a timeout, a
//! link error, the `abort` future (Ctrl-C in the CLI) — every drone that was connected is
//! landed: notify-setpoint-stop (so the high-level commander takes over from a stream), LAND
//! to the floor, a wait for the landing, STOP.

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use crazyflie_lib::subsystems::memory::{MemoryType, RawMemory};
use crazyflie_lib::{Crazyflie, NoTocCache};
use futures::future::join_all;
use thiserror::Error;
use tokio::time::{Instant, MissedTickBehavior, sleep_until, timeout};

use crate::crazyflie::generic::Setpoint;
use crate::crazyflie::hl::HlCommand;
use crate::crazyflie::script::{Action, Script, ScriptError, ScriptOptions, Via, full_state_at, script};
use crate::plan::Plan;
use crate::trajectory::Trajectory;

pub use crazyflie_lib::crazyflie_link::{Connection, LinkContext};

/// Why a live flight failed or stopped.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum LiveError {
    /// The flight script could not be built.
    #[error(transparent)]
    Script(#[from] ScriptError),
    /// An await took longer than the timeout.
    #[error("{drone}: {what} timed out after {seconds} s")]
    Timeout {
        /// The drone.
        drone: String,
        /// What was awaited.
        what: String,
        /// The timeout, seconds.
        seconds: f64,
    },
    /// The radio link or the drone reported an error.
    #[error("{drone}: {what}: {message}")]
    Link {
        /// The drone.
        drone: String,
        /// What was being done.
        what: String,
        /// The link's message.
        message: String,
    },
    /// The drone has no trajectory memory to upload to.
    #[error("{drone}: the drone reports no trajectory memory")]
    NoTrajectoryMemory {
        /// The drone.
        drone: String,
    },
    /// Ctrl-C (or the caller) stopped the flight.
    #[error("aborted (every drone was sent LAND then STOP)")]
    Aborted,
    /// A failure after which every drone was landed.
    #[error("{0} (every drone was sent LAND then STOP)")]
    Landed(Box<LiveError>),
}

/// Options of a live flight.
#[derive(Clone, Debug)]
pub struct LiveOptions {
    /// High-level commander or streamed setpoints.
    pub via: Via,
    /// The flight script's timeline and firmware.
    pub script: ScriptOptions,
    /// The longest any single await (connect, upload, send) may take.
    pub timeout: Duration,
}

impl Default for LiveOptions {
    fn default() -> Self {
        Self {
            via: Via::Hl,
            script: ScriptOptions::default(),
            timeout: Duration::from_secs(10),
        }
    }
}

/// One drone of the plan and its link.
pub struct LiveDrone {
    /// Index in the plan.
    pub index: usize,
    /// The connected drone.
    pub cf: Arc<Crazyflie>,
}

/// What was sent.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveReport {
    /// Per drone: (name, packets sent, setpoints sent, largest gap between setpoints in s).
    pub drones: Vec<(String, usize, usize, f64)>,
}

async fn bounded<T, E: std::fmt::Display>(
    limit: Duration,
    drone: &str,
    what: &str,
    fut: impl Future<Output = Result<T, E>>,
) -> Result<T, LiveError> {
    match timeout(limit, fut).await {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(LiveError::Link {
            drone: drone.to_string(),
            what: what.to_string(),
            message: e.to_string(),
        }),
        Err(_) => Err(LiveError::Timeout {
            drone: drone.to_string(),
            what: what.to_string(),
            seconds: limit.as_secs_f64(),
        }),
    }
}

/// Connects to `uri` (radio://…, usb://…) within the timeout.
pub async fn connect(context: &LinkContext, drone: &str, uri: &str, limit: Duration) -> Result<Crazyflie, LiveError> {
    bounded(
        limit,
        drone,
        &format!("connecting to {uri}"),
        Crazyflie::connect_from_uri(context, uri, NoTocCache),
    )
    .await
}

/// Connects over an already open link (a custom transport, or a virtual Crazyflie in tests).
pub async fn connect_link(drone: &str, link: Connection, limit: Duration) -> Result<Crazyflie, LiveError> {
    bounded(
        limit,
        drone,
        "connecting",
        Crazyflie::connect_from_link(link, NoTocCache),
    )
    .await
}

/// Sends one high-level command through the library.
async fn send_hl(cf: &Crazyflie, c: &HlCommand) -> crazyflie_lib::Result<()> {
    let hl = &cf.high_level_commander;
    match *c {
        HlCommand::Stop { group_mask } => hl.stop(Some(group_mask)).await,
        HlCommand::DefineTrajectory {
            id,
            kind,
            offset,
            pieces,
        } => hl.define_trajectory(id, offset, pieces, Some(kind as u8)).await,
        HlCommand::Takeoff {
            group_mask,
            height,
            yaw,
            duration,
        } => hl.take_off(height, yaw, duration, Some(group_mask)).await,
        HlCommand::Land {
            group_mask,
            height,
            yaw,
            duration,
        } => hl.land(height, yaw, duration, Some(group_mask)).await,
        HlCommand::GoTo {
            group_mask,
            relative,
            linear,
            pos,
            yaw,
            duration,
        } => {
            hl.go_to(
                pos[0],
                pos[1],
                pos[2],
                yaw,
                duration,
                relative,
                linear,
                Some(group_mask),
            )
            .await
        }
        HlCommand::StartTrajectory {
            group_mask,
            relative_position,
            relative_yaw,
            reversed,
            id,
            timescale,
        } => {
            hl.start_trajectory(
                id,
                timescale,
                relative_position,
                relative_yaw,
                reversed,
                Some(group_mask),
            )
            .await
        }
    }
}

async fn send_setpoint(cf: &Crazyflie, s: &Setpoint) -> crazyflie_lib::Result<()> {
    match s {
        Setpoint::FullState {
            pos,
            vel,
            acc,
            quat,
            rates,
        } => {
            let f = |v: &[f64; 3]| v.map(|c| c as f32);
            cf.commander
                .setpoint_full_state(f(pos), f(vel), f(acc), quat.map(|c| c as f32), f(rates))
                .await
        }
        Setpoint::Position { pos, yaw_deg } => cf.commander.setpoint_position(pos[0], pos[1], pos[2], *yaw_deg).await,
        Setpoint::Stop => cf.commander.setpoint_stop().await,
    }
}

/// Writes the script's trajectory image into the drone's trajectory memory.
async fn upload(cf: &Crazyflie, s: &Script, limit: Duration) -> Result<(), LiveError> {
    let Some(image) = s.image() else {
        return Ok(());
    };
    let device = cf
        .memory
        .get_memories(Some(MemoryType::Trajectory))
        .first()
        .map(|d| (*d).clone())
        .ok_or_else(|| LiveError::NoTrajectoryMemory { drone: s.drone.clone() })?;
    let Some(opened) = timeout(limit, cf.memory.open_memory::<RawMemory>(device))
        .await
        .map_err(|_| LiveError::Timeout {
            drone: s.drone.clone(),
            what: "opening the trajectory memory".into(),
            seconds: limit.as_secs_f64(),
        })?
    else {
        return Err(LiveError::NoTrajectoryMemory { drone: s.drone.clone() });
    };
    let memory = bounded(limit, &s.drone, "opening the trajectory memory", async { opened }).await?;
    let written = bounded(
        limit,
        &s.drone,
        "uploading the trajectory",
        memory.write(image.offset as usize, &image.bytes),
    )
    .await;
    bounded(
        limit,
        &s.drone,
        "closing the trajectory memory",
        cf.memory.close_memory(memory),
    )
    .await?;
    written
}

/// Runs one drone's script from `start`.
async fn run(
    cf: &Crazyflie,
    s: &Script,
    trajectory: &Trajectory,
    options: &LiveOptions,
    start: Instant,
) -> Result<(usize, usize, f64), LiveError> {
    let limit = options.timeout;
    let mut packets = 0;
    let mut setpoints = 0;
    let mut max_gap = 0.0f64;
    let at = |t: f64| start + Duration::from_secs_f64(t);
    let mut i = 0;
    while i < s.steps.len() {
        let step = &s.steps[i];
        match &step.action {
            Action::Upload(_) => {}
            Action::Hl(c) => {
                sleep_until(at(step.t)).await;
                bounded(limit, &s.drone, c.name(), send_hl(cf, c)).await?;
                packets += 1;
            }
            Action::Meta(_) => {
                sleep_until(at(step.t)).await;
                bounded(
                    limit,
                    &s.drone,
                    "notify-setpoint-stop",
                    cf.commander.notify_setpoint_stop(0),
                )
                .await?;
                packets += 1;
            }
            Action::Setpoint { .. } => {
                // The whole run of setpoints: on an interval that skips missed ticks, each
                // setpoint evaluated at the time it is actually sent.
                let first = i;
                while i + 1 < s.steps.len() && matches!(s.steps[i + 1].action, Action::Setpoint { .. }) {
                    i += 1;
                }
                let period = Duration::from_secs_f64(1.0 / options.script.stream_rate);
                let mission_start = at(s.mission_start);
                let end = at(s.steps[i].t);
                sleep_until(at(s.steps[first].t)).await;
                let mut ticks = tokio::time::interval(period);
                ticks.set_missed_tick_behavior(MissedTickBehavior::Skip);
                let mut last: Option<Instant> = None;
                loop {
                    let now = ticks.tick().await;
                    let plan_t =
                        (now.saturating_duration_since(mission_start).as_secs_f64()).min(trajectory.duration());
                    let sp = full_state_at(trajectory, plan_t).map_err(ScriptError::from)?;
                    bounded(limit, &s.drone, "full-state setpoint", send_setpoint(cf, &sp)).await?;
                    if let Some(prev) = last {
                        max_gap = max_gap.max((now - prev).as_secs_f64());
                    }
                    last = Some(now);
                    setpoints += 1;
                    packets += 1;
                    if now >= end {
                        break;
                    }
                }
            }
        }
        i += 1;
    }
    Ok((packets, setpoints, max_gap))
}

/// Lands one drone: notify-setpoint-stop, LAND, wait, STOP; every await bounded, errors ignored
/// (this is the last thing that can be done for it).
async fn land(cf: &Crazyflie, name: &str, options: &LiveOptions) {
    let limit = options.timeout;
    let g = options.script.group_mask;
    let _ = bounded(
        limit,
        name,
        "notify-setpoint-stop",
        cf.commander.notify_setpoint_stop(0),
    )
    .await;
    let d = options.script.land_duration as f32;
    let _ = bounded(limit, name, "land", cf.high_level_commander.land(0.0, None, d, Some(g))).await;
    tokio::time::sleep(Duration::from_secs_f64(options.script.land_duration)).await;
    let _ = bounded(limit, name, "stop", cf.high_level_commander.stop(Some(g))).await;
}

/// Flies `drones` through their scripts; on any error or when `abort` completes, lands every
/// drone. The links stay open: the caller disconnects.
pub async fn fly(
    plan: &Plan,
    drones: &[LiveDrone],
    options: &LiveOptions,
    abort: impl Future<Output = ()>,
) -> Result<LiveReport, LiveError> {
    let mut scripts = Vec::with_capacity(drones.len());
    for d in drones {
        let s = script(plan, d.index, options.via, &options.script)?;
        let traj = plan.drones[d.index].trajectory().map_err(ScriptError::from)?;
        scripts.push((s, traj));
    }
    let flight = async {
        let uploads = drones
            .iter()
            .zip(&scripts)
            .map(|(d, (s, _))| upload(&d.cf, s, options.timeout));
        for r in join_all(uploads).await {
            r?;
        }
        let start = Instant::now();
        let runs = drones
            .iter()
            .zip(&scripts)
            .map(|(d, (s, traj))| run(&d.cf, s, traj, options, start));
        let mut report = Vec::new();
        for ((_, (s, _)), r) in drones.iter().zip(&scripts).zip(join_all(runs).await) {
            let (packets, setpoints, gap) = r?;
            report.push((s.drone.clone(), packets, setpoints, gap));
        }
        Ok::<_, LiveError>(LiveReport { drones: report })
    };
    let outcome = tokio::select! {
        r = flight => r,
        () = abort => Err(LiveError::Aborted),
    };
    let result = match outcome {
        Ok(report) => Ok(report),
        Err(e) => {
            let landings = drones.iter().map(|d| land(&d.cf, &plan.drones[d.index].name, options));
            join_all(landings).await;
            Err(match e {
                LiveError::Aborted => LiveError::Aborted,
                other => LiveError::Landed(Box::new(other)),
            })
        }
    };
    // The library's methods only queue packets; give its uplink task time to send the last
    // ones (STOP) before the caller disconnects.
    tokio::time::sleep(UPLINK_DRAIN).await;
    result
}

/// How long the library's uplink queue is given to drain after the last command.
pub(crate) const UPLINK_DRAIN: Duration = Duration::from_millis(300);
