//! The self-contained HTML page: the scene as inline JSON and the viewer as inline script, so
//! the file works offline in any browser and nothing is fetched.

use super::{DRONE_COLORS, Scene, role_color};

const SCRIPT: &str = include_str!("viewer.js");

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// The page for `scene`.
pub fn html(scene: &Scene) -> String {
    // `</` inside a <script> would end it early; JSON allows the escaped form.
    let data = serde_json::to_string(scene)
        .unwrap_or_else(|_| "{}".into())
        .replace("</", "<\\/");
    let mut legend = String::new();
    for (i, d) in scene.drones.iter().enumerate() {
        let (r, g, b) = DRONE_COLORS[i % DRONE_COLORS.len()];
        legend += &format!(
            "<li><span class=\"swatch\" style=\"background:rgb({r},{g},{b})\"></span>{}</li>",
            escape(&d.name)
        );
    }
    for reg in &scene.regions {
        let (r, g, b) = role_color(reg.role);
        let role = serde_json::to_value(reg.role)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default();
        legend += &format!(
            "<li><span class=\"swatch region\" style=\"background:rgba({r},{g},{b},0.5)\"></span>{} ({role})</li>",
            escape(&reg.name)
        );
    }
    format!(
        r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{title} — stlc plan</title>
<style>
  html, body {{ margin: 0; height: 100%; font-family: sans-serif; background: #fafafa; color: #222; }}
  header {{ padding: 8px 14px; font-size: 16px; }}
  main {{ display: flex; height: calc(100% - 96px); }}
  #view {{ flex: 1; min-width: 0; height: 100%; background: #fff; cursor: grab; touch-action: none; }}
  aside {{ flex: 0 0 220px; padding: 8px 12px; overflow: auto; font-size: 13px; }}
  aside ul {{ list-style: none; padding: 0; margin: 0; }}
  .swatch {{ display: inline-block; width: 12px; height: 12px; margin-right: 6px; border-radius: 6px; vertical-align: -1px; }}
  .swatch.region {{ border-radius: 2px; }}
  footer {{ display: flex; gap: 10px; align-items: center; padding: 8px 14px; }}
  #time {{ flex: 1; }}
  #selftest {{ display: none; }}
</style>
</head>
<body>
<header><b>{title}</b> — {headline}</header>
<main>
<canvas id="view"></canvas>
<aside><ul>{legend}</ul><p>Drag to orbit, scroll to zoom.</p></aside>
</main>
<footer>
<button id="play">play</button>
<input id="time" type="range" min="0" value="0">
<span id="clock"></span>
<button id="reset">reset view</button>
</footer>
<pre id="selftest"></pre>
<script id="scene" type="application/json">{data}</script>
<script>
{SCRIPT}
</script>
</body>
</html>
"#,
        title = escape(&scene.mission),
        headline = escape(&scene.headline),
    )
}
