//! Figures and report.html (issue 19): a short run of a rig writes its figures as
//! well-formed SVG (and PNG where a font is found) whose axes span the series, `groan
//! report` writes one self-contained report.html wherever --out says and nothing into the
//! runs' folders, `--json` prints the table, and `groan analyze --figures` draws a road
//! test's channels, stages and spectra.

mod common;

use std::path::{Path, PathBuf};

/// Checks that `doc` is well-formed XML (tags nested and closed, attributes quoted) and
/// returns its elements' names in document order.
fn elements(doc: &str) -> Vec<String> {
    let mut open: Vec<String> = Vec::new();
    let mut all = Vec::new();
    let mut rest = doc;
    while let Some(i) = rest.find('<') {
        rest = &rest[i..];
        if let Some(r) = rest.strip_prefix("<?") {
            rest = &r[r.find("?>").expect("an unclosed declaration") + 2..];
            continue;
        }
        if let Some(r) = rest.strip_prefix("<!--") {
            rest = &r[r.find("-->").expect("an unclosed comment") + 3..];
            continue;
        }
        // the tag's end: the first `>` outside quotes
        let (mut quote, mut end) = (None, None);
        for (k, c) in rest.char_indices().skip(1) {
            match (quote, c) {
                (None, '"' | '\'') => quote = Some(c),
                (Some(q), c) if c == q => quote = None,
                (None, '<') => panic!("a `<` inside a tag: {}", &rest[..k.min(80)]),
                (None, '>') => {
                    end = Some(k);
                    break;
                }
                _ => {}
            }
        }
        let end = end.expect("an unclosed tag");
        let tag = &rest[1..end];
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(open.pop().as_deref(), Some(name.trim()), "a closing tag that does not match");
        } else {
            let name: String = tag.chars().take_while(|c| !c.is_whitespace() && *c != '/').collect();
            assert!(!name.is_empty(), "an element without a name");
            all.push(name.clone());
            if !tag.ends_with('/') {
                open.push(name);
            }
        }
        rest = &rest[end + 1..];
    }
    assert!(open.is_empty(), "unclosed elements: {open:?}");
    all
}

/// The texts of an SVG's `<text>` elements.
fn texts(doc: &str) -> Vec<String> {
    doc.split("<text")
        .skip(1)
        .filter_map(|t| Some(t[t.find('>')? + 1..t.find("</text>")?].trim().to_string()))
        .collect()
}

fn names(dir: &Path, ext: &str) -> Vec<String> {
    let mut n: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == ext))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    n.sort();
    n
}

/// Every file under `dir`, relative, with its length.
fn listing(dir: &Path) -> Vec<(PathBuf, u64)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((p.strip_prefix(dir).unwrap().to_path_buf(), p.metadata().unwrap().len()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn a_rig_run_draws_its_figures_and_the_report_goes_where_out_says() {
    let dir = tempfile::tempdir().unwrap();
    let case = common::root().join("cases/verification/pad_on_ring.toml");
    let o = common::groan(dir.path(), &["run", case.to_str().unwrap(), "--end-time", "0.02", "--out", "res"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let run = dir.path().join("res");
    let figures = run.join("figures");
    let svgs = names(&figures, "svg");
    assert!(common::stdout(&o).contains(&format!("figures: {} SVG", svgs.len())), "{}", common::stdout(&o));
    for f in
        ["fig13_velocities", "fig14_phase_diagram", "fig15_energies", "fig17_friction_coefficients", "contact_forces"]
    {
        assert!(svgs.contains(&f.to_string()), "no {f}.svg among {svgs:?}");
    }
    // the built-in font: PNGs on every machine
    assert_eq!(names(&figures, "png"), svgs);
    let png = std::fs::read(figures.join("fig13_velocities.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 10_000, "{} bytes", png.len());
    let series = groan::records::read_csv(&run.join("series.csv")).unwrap();
    for f in &svgs {
        let doc = std::fs::read_to_string(figures.join(format!("{f}.svg"))).unwrap();
        let el = elements(&doc);
        assert_eq!(el.first().map(String::as_str), Some("svg"), "{f}");
        assert!(el.iter().filter(|e| *e == "polyline" || *e == "path").count() >= 2, "{f}: no curves");
        assert!(texts(&doc).iter().any(|t| t.starts_with("Fig. ") || t.starts_with("Contact")), "{f}: no title");
    }
    // the velocities' time axis: its last tick within the run's last tenth, a curve a
    // velocity and one a legend entry
    let doc = std::fs::read_to_string(figures.join("fig13_velocities.svg")).unwrap();
    let ticks: Vec<f64> = texts(&doc).iter().filter_map(|t| t.parse().ok()).collect();
    let end = series.end();
    let last = ticks.iter().cloned().filter(|t| *t <= end * 1.05).fold(f64::NEG_INFINITY, f64::max);
    assert!(last > 0.85 * end && last <= end * 1.05, "the last time tick {last} of a run to {end} s");
    assert!(texts(&doc).iter().any(|t| t == "time [s]") && texts(&doc).iter().any(|t| t == "disc"));

    // report.html elsewhere: the run's folder is left as it was
    let before = listing(&run);
    let o = common::groan(dir.path(), &["report", "res", "--out", "rep"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_eq!(listing(&run), before, "report --out wrote into the run's folder");
    let html = std::fs::read_to_string(dir.path().join("rep/report.html")).unwrap();
    let table = common::stdout(&o);
    let slip_row = table.lines().find(|l| l.starts_with("first slip")).unwrap();
    let slip = slip_row.split_whitespace().rev().nth(1).unwrap();
    assert!(html.contains(&format!("<td>{slip} s</td>")), "the first slip {slip} s is not in report.html");
    assert!(html.matches("<svg").count() >= svgs.len(), "{} inline figures", html.matches("<svg").count());
    assert!(
        !html.contains("http:") && !html.contains("https:") && !html.contains("src="),
        "report.html loads something"
    );
    elements(&html.replace("<!DOCTYPE html>", "").replace("<br>", "<br/>").replace("<meta charset=\"utf-8\">", ""));
    // --json: the same table, and report.html into the first run's folder by default
    let o = common::groan(dir.path(), &["report", "res", "--json"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&common::stdout(&o)).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows[0]["quantity"], "run");
    let first = rows.iter().find(|r| r["quantity"].as_str().unwrap().starts_with("first slip")).unwrap();
    assert_eq!(first["runs"][0], format!("{slip} s"));
    assert!(run.join("report.html").exists());
}

#[test]
fn analyze_draws_the_road_tests_channels_stages_and_spectra() {
    let dir = tempfile::tempdir().unwrap();
    let asset = common::root().join("assets/road_test/synthetic_creep_groan.csv");
    let o = common::groan(dir.path(), &["analyze", asset.to_str().unwrap(), "--figures", "figs"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let svgs = names(&dir.path().join("figs"), "svg");
    // the stages: quiet, aperiodic, double-period, single-period, quiet (see signal_cli.rs)
    for c in ["caliper_acceleration_x", "microphone"] {
        for f in ["signal", "spectrogram", "stage2_phase_diagram", "stage3_spectrum", "stage4_phase_diagram"] {
            assert!(svgs.contains(&format!("{c}_{f}")), "no {c}_{f}.svg among {svgs:?}");
        }
        assert!(!svgs.contains(&format!("{c}_stage1_spectrum")), "a quiet stage's spectrum");
    }
    // the spectrogram: a heat map of cells and its colour bar in dB
    let doc = std::fs::read_to_string(dir.path().join("figs/caliper_acceleration_x_spectrogram.svg")).unwrap();
    let el = elements(&doc);
    assert!(el.iter().filter(|e| *e == "rect").count() > 1000, "{} cells", el.len());
    assert!(texts(&doc).iter().any(|t| t.starts_with("amplitude [dB")), "no colour bar label");
    assert!(common::stdout(&o).contains("figures: "), "{}", common::stdout(&o));
    // nothing beside the folder given
    let mut top: Vec<String> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    top.sort();
    assert_eq!(top, ["figs"]);
}
