//! Minimum-jerk splines, feasibility (Theorems 4.1/4.2) and the waypoint-to-sample map L.
