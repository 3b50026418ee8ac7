//! `stlc fly --uri`: live flight through crazyflie-lib (feature `crazyflie`).

use std::io::Write;
use std::sync::Arc;
use std::time::Duration;

use stlc_runtime::crazyflie::script::{ScriptOptions, Via};
use stlc_runtime::live::{LinkContext, LiveDrone, LiveOptions, connect};
use stlc_runtime::plan::Plan;

use super::{Outcome, Reporter};
use stlc::diag::Code;

/// The longest any single await of the flight (connect, upload, send) may take.
const TIMEOUT: Duration = Duration::from_secs(10);

/// Reads `DRONE=URI` pairs; every drone of the plan needs exactly one.
fn targets(plan: &Plan, uris: &[String]) -> Result<Vec<(usize, String)>, String> {
    let names = plan.drone_names();
    let mut out: Vec<(usize, String)> = Vec::new();
    for u in uris {
        let Some((name, uri)) = u.split_once('=') else {
            return Err(format!(
                "--uri `{u}`: expected DRONE=URI, e.g. drones[0]=radio://0/80/2M/E7E7E7E7E7"
            ));
        };
        let Some(index) = names.iter().position(|n| n == name.trim()) else {
            return Err(format!(
                "--uri `{u}`: the plan has no drone `{name}` (it has {})",
                names.join(", ")
            ));
        };
        if out.iter().any(|(i, _)| *i == index) {
            return Err(format!("--uri: drone `{name}` is given twice"));
        }
        out.push((index, uri.trim().to_string()));
    }
    let missing: Vec<&str> = names
        .iter()
        .enumerate()
        .filter(|(i, _)| !out.iter().any(|(j, _)| j == i))
        .map(|(_, n)| n.as_str())
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "--uri: no URI for {} (every drone of the plan flies)",
            missing.join(", ")
        ));
    }
    out.sort();
    Ok(out)
}

pub fn fly(plan: &Plan, via: Via, script: &ScriptOptions, uris: &[String], json: bool, reporter: &Reporter) -> Outcome {
    let targets = match targets(plan, uris) {
        Ok(t) => t,
        Err(e) => return reporter.fail_plain(Outcome::UsageOrIo, Code::InvalidUsage, e),
    };
    // Every script is built (and checked against the firmware's limits) before any radio work.
    for (index, _) in &targets {
        if let Err(e) = stlc_runtime::crazyflie::script::script(plan, *index, via, script) {
            return reporter.fail_plain(Outcome::InvalidInput, Code::ExportFailed, e.to_string());
        }
    }
    let runtime = match tokio::runtime::Builder::new_multi_thread().enable_all().build() {
        Ok(r) => r,
        Err(e) => {
            return reporter.fail_plain(
                Outcome::UsageOrIo,
                Code::FlightFailed,
                format!("cannot start the async runtime: {e}"),
            );
        }
    };
    let options = LiveOptions {
        via,
        script: script.clone(),
        timeout: TIMEOUT,
    };
    // The radio driver panics (in its own threads) when it cannot open USB at all; a panic
    // there must end as an error message, not as a crash with a backtrace.
    std::panic::set_hook(Box::new(|info| {
        let what = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        eprintln!("error: the radio driver failed: {what}");
    }));
    runtime.block_on(async {
        let Ok(context) = tokio::task::spawn_blocking(|| Arc::new(LinkContext::new())).await else {
            return reporter.fail_plain(
                Outcome::UsageOrIo,
                Code::FlightFailed,
                "cannot open the radio (is a Crazyradio plugged in, and is USB accessible?)",
            );
        };
        let mut drones = Vec::new();
        for (index, uri) in &targets {
            let name = plan.drones[*index].name.clone();
            eprintln!("connecting {name} at {uri} ...");
            let (ctx, uri2, name2) = (context.clone(), uri.clone(), name.clone());
            let connected = tokio::spawn(async move { connect(&ctx, &name2, &uri2, TIMEOUT).await }).await;
            match connected {
                Ok(Ok(cf)) => drones.push(LiveDrone {
                    index: *index,
                    cf: Arc::new(cf),
                }),
                Ok(Err(e)) => {
                    disconnect(&drones).await;
                    return reporter.fail_plain(Outcome::UsageOrIo, Code::FlightFailed, format!("{e}; nothing was flown"));
                }
                Err(_) => {
                    disconnect(&drones).await;
                    return reporter.fail_plain(
                        Outcome::UsageOrIo,
                        Code::FlightFailed,
                        format!("{name}: cannot open {uri} (is a Crazyradio plugged in, and is USB accessible?); nothing was flown"),
                    );
                }
            }
        }
        eprintln!(
            "flying {} ({}, via {}); Ctrl-C lands every drone",
            plan.mission,
            super::drone_count(drones.len()),
            via.as_str()
        );
        let abort = async {
            let _ = tokio::signal::ctrl_c().await;
            eprintln!("Ctrl-C: landing every drone ...");
        };
        let result = stlc_runtime::live::fly(plan, &drones, &options, abort).await;
        disconnect(&drones).await;
        match result {
            Ok(report) => {
                for (name, packets, setpoints, gap) in &report.drones {
                    if json {
                        outln!(
                            "{}",
                            serde_json::json!({"drone": name, "packets": packets, "setpoints": setpoints, "max_setpoint_gap_s": gap})
                        );
                    } else {
                        outln!("  {name:<14} {packets} packets ({setpoints} setpoints, largest gap {:.3} s)", gap);
                    }
                }
                outln!("flight complete: every drone landed and stopped");
                Outcome::Success
            }
            Err(e) => reporter.fail_plain(Outcome::InvalidInput, Code::FlightFailed, e.to_string()),
        }
    })
}

async fn disconnect(drones: &[LiveDrone]) {
    for d in drones {
        let _ = tokio::time::timeout(TIMEOUT, d.cf.disconnect()).await;
    }
}
