//! The pictures as a browser draws them: every `run --plot` SVG and the
//! `batch --html` page are loaded in headless Chromium, which lays them out
//! with real fonts; `tests/browser/check.js` measures every text's box and
//! the page's width, and this test asserts on what it measured:
//!
//! - no two labels overlap and none is cut off by its figure's edge;
//! - the legend, the phase names, the thresholds and the events are there;
//! - neighbouring tick labels never read alike;
//! - the report reads on a 390 px phone: nothing widens the page, the body
//!   text is at least 16 px and every figure fits the screen.
//!
//! Chromium comes from Debian's `chromium` package (`.ci/run` installs it);
//! `CHROMIUM=/path` picks another. Without one the test fails and says how
//! to get one: a picture check that passes without a browser checks nothing.

mod support;

use std::path::{Path, PathBuf};
use std::process::Command;
use support::{cli, root, tmp};

fn chromium() -> PathBuf {
    if let Some(p) = std::env::var_os("CHROMIUM") {
        return PathBuf::from(p);
    }
    for name in ["chromium", "chromium-browser", "google-chrome"] {
        if let Some(dir) = std::env::var_os("PATH")
            .iter()
            .flat_map(std::env::split_paths)
            .find(|d| d.join(name).is_file())
        {
            return dir.join(name);
        }
    }
    panic!(
        "tests/browser.rs renders the plots and the HTML report in headless Chromium: \
         install it (`apt-get install chromium`, as .ci/run does) or set CHROMIUM=/path/to/chrome"
    )
}

#[derive(serde::Deserialize, Debug)]
struct Page {
    viewport: f64,
    scroll_width: f64,
    body_font_px: f64,
    svgs: Vec<Svg>,
}

#[derive(serde::Deserialize, Debug)]
struct Svg {
    index: usize,
    #[serde(rename = "box")]
    bounds: Box,
    scale: f64,
    texts: Vec<Text>,
}

#[derive(serde::Deserialize, Debug, Clone)]
struct Text {
    text: String,
    #[serde(rename = "box")]
    bounds: Box,
    size: f64,
}

#[derive(serde::Deserialize, Debug, Clone, Copy)]
struct Box {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Box {
    fn overlap(&self, o: &Box) -> f64 {
        let w = self.x1.min(o.x1) - self.x0.max(o.x0);
        let h = self.y1.min(o.y1) - self.y0.max(o.y0);
        if w > 0.0 && h > 0.0 { w * h } else { 0.0 }
    }
    fn inside(&self, o: &Box, slack: f64) -> bool {
        self.x0 >= o.x0 - slack
            && self.x1 <= o.x1 + slack
            && self.y0 >= o.y0 - slack
            && self.y1 <= o.y1 + slack
    }
}

/// Load `html` (a copy with the checker script appended) in Chromium at
/// `width` px and read back what the script measured.
fn measure(html: &Path, width: u32) -> Page {
    let script = std::fs::read_to_string(root().join("tests/browser/check.js")).unwrap();
    let page = std::fs::read_to_string(html).unwrap();
    let body = page.rfind("</body>").unwrap_or(page.len());
    let checked = html.with_extension("checked.html");
    std::fs::write(
        &checked,
        format!(
            "{}<script>{script}</script>{}",
            &page[..body],
            &page[body..]
        ),
    )
    .unwrap();
    let profile = tmp();
    let out = Command::new(chromium())
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(format!("--window-size={width},900"))
        .arg("--virtual-time-budget=5000")
        .arg("--dump-dom")
        .arg(format!("file://{}", checked.display()))
        .output()
        .expect("chromium starts");
    let dom = String::from_utf8_lossy(&out.stdout);
    let start = dom
        .rfind("<pre id=\"taskframe-check\"")
        .and_then(|i| dom[i..].find('>').map(|j| i + j + 1))
        .unwrap_or_else(|| {
            panic!(
                "no measurement in Chromium's DOM of {}: {}",
                html.display(),
                String::from_utf8_lossy(&out.stderr)
            )
        });
    let end = start + dom[start..].find("</pre>").unwrap();
    let json = dom[start..end]
        .replace("&quot;", "\"")
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&");
    serde_json::from_str(&json).unwrap_or_else(|e| panic!("{e}: {json}"))
}

/// An SVG in an HTML page of its own, at its own size.
fn page_of(svg: &Path) -> PathBuf {
    let html = svg.with_extension("html");
    let text = std::fs::read_to_string(svg).unwrap();
    std::fs::write(
        &html,
        format!("<!DOCTYPE html><html><body style=\"margin:0\">{text}</body></html>"),
    )
    .unwrap();
    html
}

/// Labels that overlap (more than 2 px², a pixel's antialiasing) or stick
/// out of their figure.
fn layout_faults(svg: &Svg) -> Vec<String> {
    let mut faults = Vec::new();
    for (i, a) in svg.texts.iter().enumerate() {
        if !a.bounds.inside(&svg.bounds, 0.5) {
            faults.push(format!("`{}` is cut off at the figure's edge", a.text));
        }
        for b in &svg.texts[i + 1..] {
            if a.bounds.overlap(&b.bounds) > 2.0 {
                faults.push(format!("`{}` overlaps `{}`", a.text, b.text));
            }
        }
    }
    faults
}

/// Tick labels that read alike: the same number twice on one axis. An
/// axis's labels are a run of numbers evenly spaced along one column (the
/// same right edge) or one row (the same baseline); a panel below or beside
/// starts another run (a jump of more than 120 px, or a change of spacing).
fn repeated_ticks(svg: &Svg) -> Vec<String> {
    let numeric: Vec<&Text> = svg
        .texts
        .iter()
        .filter(|t| t.text.parse::<f64>().is_ok())
        .collect();
    let mut faults = Vec::new();
    let lines = |key: fn(&Box) -> f64, along: fn(&Box) -> f64| {
        let mut groups: Vec<(f64, Vec<&Text>)> = Vec::new();
        for t in &numeric {
            match groups
                .iter_mut()
                .find(|g| (g.0 - key(&t.bounds)).abs() < 0.5)
            {
                Some(g) => g.1.push(t),
                None => groups.push((key(&t.bounds), vec![t])),
            }
        }
        let mut runs = Vec::new();
        for (_, mut g) in groups {
            g.sort_by(|a, b| along(&a.bounds).total_cmp(&along(&b.bounds)));
            let mut run: Vec<&Text> = Vec::new();
            let mut gap: Option<f64> = None;
            for t in g {
                if let Some(last) = run.last() {
                    let d = along(&t.bounds) - along(&last.bounds);
                    // ticks are at most ~120 px apart; panels further
                    match gap {
                        _ if d > 120.0 * svg.scale => {
                            runs.push(std::mem::take(&mut run));
                            gap = None;
                        }
                        Some(g0) if (d - g0).abs() > 2.0 => {
                            runs.push(std::mem::take(&mut run));
                            gap = None;
                        }
                        None => gap = Some(d),
                        _ => {}
                    }
                }
                run.push(t);
            }
            runs.push(run);
        }
        runs
    };
    let columns = lines(|b| b.x1, |b| b.y0);
    let rows = lines(|b| b.y1, |b| b.x0);
    for run in columns.iter().chain(&rows) {
        for (i, a) in run.iter().enumerate() {
            if run[i + 1..].iter().any(|b| b.text == a.text) {
                faults.push(format!(
                    "tick `{}` twice on one axis ({:?})",
                    a.text, a.bounds
                ));
            }
        }
    }
    faults
}

fn has(svg: &Svg, text: &str) -> bool {
    svg.texts
        .iter()
        .any(|t| t.text.contains(text) && t.bounds.x1 > t.bounds.x0 && t.bounds.y1 > t.bounds.y0)
}

#[test]
fn every_plot_reads_in_a_browser() {
    let d = tmp();
    // what each example's plot must show (beyond the axes and the legend)
    let tasks: &[(&str, &[&str])] = &[
        ("peg_insertion", &["approach", "insert", "reached `done`"]),
        ("door_opening", &["open"]),
        (
            "blackboard",
            &[
                "write",
                "top view",
                "commanded path",
                "mean fz > 3 N during write",
            ],
        ),
        ("force_1dof", &[]),
        ("screw_driving", &[]),
        ("peg_jamming", &[]),
        ("ur5e_wiping", &[]),
        ("crank", &[]),
    ];
    let mut faults = Vec::new();
    for (task, wanted) in tasks {
        let svg = d.path().join(format!("{task}.svg"));
        let file = format!("tasks/{task}.task");
        let out = support::tf()
            .args(["run", &file, "--plot", svg.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(
            svg.exists(),
            "{task}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let page = measure(&page_of(&svg), 1100);
        assert_eq!(page.svgs.len(), 1, "{task}");
        let s = &page.svgs[0];
        for w in [
            "measured",
            "setpoint",
            "position",
            "t [s]",
            "compliance frame axes in world",
        ]
        .iter()
        .chain(wanted.iter())
        {
            assert!(has(s, w), "{task}: no `{w}` drawn");
        }
        // the frame glyph: its axes' letters, in each phase's cell
        assert!(
            s.texts.iter().filter(|t| t.text == "z").count() >= 1,
            "{task}"
        );
        faults.extend(
            layout_faults(s)
                .into_iter()
                .chain(repeated_ticks(s))
                .map(|f| format!("{task}: {f}")),
        );
    }
    assert!(faults.is_empty(), "{}", faults.join("\n"));
}

#[test]
fn the_html_report_reads_on_a_phone_and_its_figures_in_a_browser() {
    let d = tmp();
    // a 1-D sweep (margin over a parameter) with failures, a 2-D random one
    // (scatter) and a 2-D grid (heat map)
    let manifest = d.path().join("m.yaml");
    std::fs::write(
        &manifest,
        format!(
            "seed: 5\ncases:\n  - task: {root}/tasks/force_robustness.task\n    label: stiffness\n    sweep:\n      grid:\n        environment.wall.stiffness.estimate: [2500 N/m, 5000 N/m, 1e4 N/m, 2e4 N/m, 4e4 N/m]\n    expect: any\n  - task: {root}/tasks/force_robustness.task\n    label: plane\n    sweep:\n      random:\n        samples: 12\n        params:\n          environment.wall.stiffness.estimate: {{ log_uniform: [2.5e3 N/m, 4e4 N/m] }}\n          plant.model.mass: {{ uniform: [0.6667 kg, 1.5 kg] }}\n    expect: any\n  - task: {root}/tasks/force_robustness.task\n    label: grid\n    sweep:\n      grid:\n        environment.wall.stiffness.estimate: [2500 N/m, 1e4 N/m, 4e4 N/m]\n        plant.model.mass: [0.6667 kg, 1.5 kg]\n    expect: any\n",
            root = root().display()
        ),
    )
    .unwrap();
    let (html, json) = (d.path().join("r.html"), d.path().join("r.json"));
    cli(
        &[
            "batch",
            manifest.to_str().unwrap(),
            "--html",
            html.to_str().unwrap(),
            "--json",
            json.to_str().unwrap(),
        ],
        0,
    );
    let text = std::fs::read_to_string(&html).unwrap();
    assert!(text.contains("colour: the margin of"), "margin key");
    assert!(
        text.contains("each cell: the pass rate"),
        "the grid's heat map"
    );
    assert!(
        text.contains(&format!("taskframe run --replay {}", json.display())),
        "the short replay command"
    );
    // on a phone: nothing widens the page, type is readable, figures fit
    let phone = measure(&html, 390);
    assert!(
        phone.scroll_width <= phone.viewport + 0.5,
        "the page is {} px wide on a {} px screen",
        phone.scroll_width,
        phone.viewport
    );
    assert!(phone.body_font_px >= 16.0, "{} px", phone.body_font_px);
    for s in &phone.svgs {
        assert!(
            s.bounds.x1 <= phone.viewport + 0.5,
            "figure {} is wider than the screen",
            s.index
        );
    }
    // on a desktop: the figures' labels neither overlap nor stick out, the
    // sweep's axes name their parameters, a log axis has 1-2-5 ticks
    let desk = measure(&html, 1200);
    assert!(
        desk.svgs.len() >= 3,
        "sweeps and worst cases: {}",
        desk.svgs.len()
    );
    let mut faults = Vec::new();
    for s in &desk.svgs {
        faults.extend(layout_faults(s));
        faults.extend(repeated_ticks(s));
        for t in &s.texts {
            assert!(
                t.size * s.scale >= 11.0,
                "`{}` drawn at {} px",
                t.text,
                t.size * s.scale
            );
        }
    }
    assert!(faults.is_empty(), "{}", faults.join("\n"));
    let first = &desk.svgs[0];
    assert!(
        has(first, "margin [N]") || has(first, "margin ["),
        "the strip plots the margin"
    );
    let ticks: Vec<&str> = first.texts.iter().map(|t| t.text.as_str()).collect();
    for v in ["5000", "10000", "20000"] {
        assert!(ticks.contains(&v), "log ticks {ticks:?}");
    }
}
