//! Crazyswarm2 / uav_trajectories CSV: one row per piece, 33 columns
//! (`duration,x^0,…,x^7,y^0,…,y^7,z^0,…,z^7,yaw^0,…,yaw^7`), local time, ascending powers,
//! metres and radians: the raw `poly4d` piece in text. Our quintics fill c₀…c₅, yaw is 0.
//! Numbers are written in Rust's shortest round-trip form (17 significant digits at most),
//! so reading a row back gives the plan's coefficients exactly.

use crate::trajectory::Piece;

/// The header row (Crazyswarm2's `figure8.csv` spelling, without its trailing comma).
pub(crate) fn header() -> String {
    let mut h = String::from("duration");
    for axis in ["x", "y", "z", "yaw"] {
        for j in 0..8 {
            h.push_str(&format!(",{axis}^{j}"));
        }
    }
    h
}

/// The CSV of one drone's pieces, header included.
pub fn csv(pieces: &[Piece]) -> String {
    let mut out = header();
    out.push('\n');
    for p in pieces {
        out.push_str(&format!("{}", p.duration));
        for axis in &p.coeffs {
            for c in axis {
                out.push_str(&format!(",{c}"));
            }
            out.push_str(",0,0");
        }
        out.push_str(&",0".repeat(8));
        out.push('\n');
    }
    out
}
