//! Reading recorded or simulated fleet trajectories (CSV traces).
