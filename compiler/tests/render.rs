//! Pictures of a plan: the SVG's structure, the PNG's size and content, the HTML page's
//! self-containment, and the page itself in headless Chromium (loaded, drawn, slider moved).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use stlc::driver;
use stlc::margins;
use stlc::planning::{self, Starts};
use stlc::render::{self, PlanDrone, Role, Scene};
use stlc::verify::{self, Options};
use stlc_runtime::optimize::{Mode, PlannerOptions};
use stlc_runtime::trajectory::{Piece, Trajectory};

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// The reach-avoid mission with two drones, planned and verified once for all tests.
fn scene() -> &'static Scene {
    static SCENE: OnceLock<Scene> = OnceLock::new();
    SCENE.get_or_init(|| {
        let set = [stlc::check::Override::parse("D=2").unwrap()];
        let mut front = driver::check_path(&root().join("examples/reach_avoid.fbl"), &set).unwrap();
        let compiled = front.compile().unwrap();
        let mission = front.mission.clone().unwrap();
        let starts = planning::start_positions(&compiled, &mission, &Starts::Random(3)).unwrap();
        let options = PlannerOptions {
            mode: Mode::Boolean,
            ..PlannerOptions::default()
        };
        let plan = planning::plan(&compiled, &mission, &starts, options).unwrap();
        let drones: Vec<PlanDrone> = plan
            .drones
            .iter()
            .map(|d| PlanDrone {
                name: d.name.clone(),
                waypoints: d.waypoints.clone(),
                trajectory: Trajectory::new(
                    d.pieces
                        .iter()
                        .map(|p| Piece {
                            duration: p.duration,
                            coeffs: [p.x, p.y, p.z],
                        })
                        .collect(),
                )
                .unwrap(),
            })
            .collect();
        let trajs: Vec<Trajectory> = drones.iter().map(|d| d.trajectory.clone()).collect();
        let v = verify::verify_plan(&compiled, &mission, &trajs, None, &Options::default()).unwrap();
        let conjuncts = margins::conjuncts(&mission, &compiled, None).unwrap();
        render::scene(&mission, &drones, &conjuncts, &v.margins, "test".into()).unwrap()
    })
}

#[test]
fn regions_are_coloured_by_their_role() {
    let s = scene();
    let role = |n: &str| s.regions.iter().find(|r| r.name == n).unwrap().role;
    assert_eq!(role("goal"), Role::Reached);
    assert_eq!(role("unsafe"), Role::Avoided);
    // The corridor is a condition (`(d in corridor) -> …`), the walls are avoided.
    let mut front = driver::check_path(&root().join("examples/corridor.fbl"), &[]).unwrap();
    let _ = front.compile().unwrap();
    let roles = render::roles::region_roles(front.mission.as_ref().unwrap());
    let names: Vec<&str> = front
        .mission
        .as_ref()
        .unwrap()
        .regions
        .iter()
        .map(|r| r.name.as_str())
        .collect();
    assert_eq!(names, ["east", "corridor", "wall_n", "wall_s"]);
    assert_eq!(roles, [Role::Reached, Role::Other, Role::Avoided, Role::Avoided]);
}

#[test]
fn svg_has_the_expected_panels_and_paths() {
    let s = scene();
    let text = render::plot::svg(s).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("well-formed SVG");
    let group = |id: &str| {
        doc.descendants()
            .find(|n| n.has_tag_name("g") && n.attribute("id") == Some(id))
            .unwrap_or_else(|| panic!("no <g id=\"{id}\">"))
    };
    let count = |g: roxmltree::Node, tag: &str| g.descendants().filter(|n| n.has_tag_name(tag)).count();
    let texts = |g: roxmltree::Node| -> Vec<String> {
        g.descendants()
            .filter(|n| n.has_tag_name("text"))
            .filter_map(|n| n.text().map(|t| t.trim().to_string()))
            .collect()
    };
    assert!(texts(group("title")).iter().any(|t| t.contains("reach_avoid")));
    for id in ["top-view", "side-view"] {
        let g = group(id);
        // One trajectory polyline per drone (plus the mesh's lines).
        assert!(count(g, "polyline") >= s.drones.len(), "{id}");
        // Each region's projection is a filled polygon.
        assert!(
            count(g, "polygon") >= s.regions.len(),
            "{id}: {} polygons",
            count(g, "polygon")
        );
        // Waypoints are circles: N per drone.
        let waypoints: usize = s.drones.iter().map(|d| d.waypoints.len() - 1).sum();
        assert!(count(g, "circle") >= waypoints, "{id}");
        let t = texts(g);
        for name in ["goal", "unsafe", "drones[0]", "drones[1]"] {
            assert!(t.iter().any(|x| x == name), "{id} lacks the label {name}: {t:?}");
        }
    }
    let g = group("robustness");
    assert!(!s.series.is_empty());
    assert!(count(g, "polyline") >= s.series.len());
    let t = texts(g);
    for series in &s.series {
        assert!(t.iter().any(|x| x == &series.label), "legend lacks {}", series.label);
    }
}

#[test]
fn png_has_the_picture_size_and_is_not_blank() {
    let bytes = render::plot::png(scene()).unwrap();
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (render::plot::WIDTH, render::plot::HEIGHT));
    let px = &buf[..info.buffer_size()];
    let pixels = px.len() / 3;
    let painted = px.chunks(3).filter(|c| c.iter().any(|&v| v < 245)).count();
    let mut colours: Vec<[u8; 3]> = px.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(painted * 20 > pixels, "only {painted} of {pixels} pixels painted");
    assert!(colours.len() > 50, "only {} colours", colours.len());
}

fn html_file() -> PathBuf {
    let html = render::html::html(scene());
    let path = std::env::temp_dir().join(format!("stlc-render-{}.html", std::process::id()));
    std::fs::write(&path, html).unwrap();
    path
}

#[test]
fn html_is_one_self_contained_file() {
    let html = render::html::html(scene());
    assert!(html.contains("<script id=\"scene\" type=\"application/json\">"));
    assert!(html.contains("<canvas id=\"view\">"));
    for external in ["src=", "<link", "http://", "https://", "import(", "fetch("] {
        assert!(
            !html.contains(external),
            "the page refers to something outside itself: {external}"
        );
    }
    // The scene data round-trips out of the page.
    let start = html.find("type=\"application/json\">").unwrap() + "type=\"application/json\">".len();
    let end = start + html[start..].find("</script>").unwrap();
    let v: serde_json::Value = serde_json::from_str(&html[start..end].replace("<\\/", "</")).unwrap();
    assert_eq!(v["drones"].as_array().unwrap().len(), 2);
}

/// The Chromium binary: `STLC_CHROMIUM`, or `chromium` / `chromium-browser` on the PATH.
fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("STLC_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|d| ["chromium", "chromium-browser"].map(|n| d.join(n)))
        .find(|p| p.is_file())
}

#[test]
fn html_page_draws_and_its_slider_moves_the_drones_in_headless_chromium() {
    let Some(browser) = chromium() else {
        // CI installs Chromium (.ci/run); elsewhere say what was skipped.
        assert!(
            std::env::var_os("CI").is_none(),
            "Chromium is not installed, but CI must run this test"
        );
        eprintln!("skipped: no chromium on the PATH (apt-get install chromium, or set STLC_CHROMIUM)");
        return;
    };
    let page = html_file();
    let profile = std::env::temp_dir().join(format!("stlc-chromium-{}", std::process::id()));
    let out = std::process::Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--window-size=1200,800",
            "--virtual-time-budget=5000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg("--dump-dom")
        .arg(format!("file://{}#selftest", page.display()))
        .output()
        .expect("chromium runs");
    let _ = std::fs::remove_dir_all(&profile);
    let _ = std::fs::remove_file(&page);
    let dom = String::from_utf8_lossy(&out.stdout);
    let start = dom
        .find("<pre id=\"selftest\">")
        .unwrap_or_else(|| panic!("no self-test output; stderr: {}", String::from_utf8_lossy(&out.stderr)))
        + "<pre id=\"selftest\">".len();
    let end = start + dom[start..].find("</pre>").unwrap();
    let result: serde_json::Value = serde_json::from_str(&dom[start..end])
        .unwrap_or_else(|e| panic!("self-test said {:?} ({e})", &dom[start..end]));
    assert_eq!(result["ok"], true, "{result}");
    assert_eq!(result["moved"], result["moving"], "{result}");
    assert!(result["painted"].as_u64().unwrap() > 1000, "{result}");
}

#[test]
#[ignore = "writes the pictures to target/render-preview for a look"]
fn write_preview() {
    let dir = root().join("target/render-preview");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("plan.png"), render::plot::png(scene()).unwrap()).unwrap();
    std::fs::write(dir.join("plan.svg"), render::plot::svg(scene()).unwrap()).unwrap();
    std::fs::write(dir.join("plan.html"), render::html::html(scene())).unwrap();
}
