//! report.html: one self-contained page (styles inline, figures as inline SVG, nothing
//! loaded from elsewhere) with the paper's table, each run's stages and the runs' figures
//! side by side, one column a run.

/// A row of the table: what, the paper's value, each run's.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Row {
    pub quantity: String,
    pub paper: String,
    pub runs: Vec<String>,
}

/// One run's part of the page.
#[derive(Debug, Clone, PartialEq)]
pub struct RunPage {
    /// The column's heading.
    pub name: String,
    /// The run's folder, as given.
    pub folder: String,
    /// The stages, a line each ("0.66-1.41 s aperiodic").
    pub stages: Vec<String>,
    /// The figures: file name (without extension), title, SVG document.
    pub figures: Vec<(String, String, String)>,
}

/// `s` with `&`, `<`, `>` and `"` escaped.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// An SVG document as an element of the page: without its XML declaration and namespace
/// (an inline `<svg>` in HTML has it implied), scaled to its column.
fn inline_svg(doc: &str) -> String {
    let start = doc.find("<svg").unwrap_or(0);
    doc[start..].replacen(" xmlns=\"http://www.w3.org/2000/svg\"", "", 1)
}

const STYLE: &str = "body{font-family:sans-serif;margin:1.5em;color:#222}\
table{border-collapse:collapse;margin:1em 0}\
td,th{border:1px solid #bbb;padding:0.3em 0.6em;text-align:left;vertical-align:top}\
th{background:#eee}\
.figures{table-layout:fixed;width:100%}\
.figures td{padding:0.2em}\
.figures svg{width:100%;height:auto;display:block}\
.missing{color:#888;font-style:italic}\
h3{margin:1.2em 0 0.3em}";

/// The page.
pub fn page(title: &str, rows: &[Row], runs: &[RunPage]) -> String {
    let mut h = String::new();
    h += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
    h += &format!("<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n", escape(title));
    h += &format!("<h1>{}</h1>\n", escape(title));
    h += "<h2>The paper's table</h2>\n<table class=\"paper\">\n";
    for (k, r) in rows.iter().enumerate() {
        let cell = if k == 0 { "th" } else { "td" };
        h += &format!("<tr><{cell}>{}</{cell}><{cell}>{}</{cell}>", escape(&r.quantity), escape(&r.paper));
        for v in &r.runs {
            h += &format!("<{cell}>{}</{cell}>", escape(v));
        }
        h += "</tr>\n";
    }
    h += "</table>\n<h2>Stages of the caliper acceleration in X</h2>\n<table>\n<tr>";
    for r in runs {
        h += &format!("<th>{}<br><small>{}</small></th>", escape(&r.name), escape(&r.folder));
    }
    h += "</tr>\n<tr>";
    for r in runs {
        let lines: Vec<String> = r.stages.iter().map(|s| escape(s)).collect();
        h += &format!("<td>{}</td>", if lines.is_empty() { "none".into() } else { lines.join("<br>") });
    }
    h += "</tr>\n</table>\n<h2>Figures</h2>\n";
    // every figure any run has, in the order the runs give them
    let mut names: Vec<&str> = Vec::new();
    for r in runs {
        for (n, _, _) in &r.figures {
            if !names.contains(&n.as_str()) {
                names.push(n);
            }
        }
    }
    for n in names {
        let title = runs.iter().flat_map(|r| &r.figures).find(|f| f.0 == n).map_or("", |f| f.1.as_str());
        h += &format!("<h3 id=\"{}\">{}</h3>\n<table class=\"figures\"><tr>", escape(n), escape(title));
        for r in runs {
            match r.figures.iter().find(|f| f.0 == n) {
                Some((_, _, svg)) => h += &format!("<td>{}</td>", inline_svg(svg)),
                None => h += &format!("<td class=\"missing\">{}: no such figure</td>", escape(&r.name)),
            }
        }
        h += "</tr></table>\n";
    }
    h += "</body>\n</html>\n";
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_escapes_text_and_inlines_each_runs_figure_in_its_column() {
        let rows = vec![
            Row { quantity: "run".into(), paper: "paper".into(), runs: vec!["a".into(), "b".into()] },
            Row { quantity: "axes".into(), paper: "X > Y".into(), runs: vec!["X > Z > Y".into(), "-".into()] },
        ];
        let svg =
            "<?xml version=\"1.0\"?>\n<svg width=\"10\" xmlns=\"http://www.w3.org/2000/svg\"><text>t</text></svg>";
        let run = |name: &str, figs: Vec<(String, String, String)>| RunPage {
            name: name.into(),
            folder: "dir".into(),
            stages: vec!["0.1-0.2 s quiet".into()],
            figures: figs,
        };
        let runs = [
            run("a", vec![("f1".into(), "Fig. 1".into(), svg.into())]),
            run("b", vec![("f2".into(), "Fig. 2".into(), svg.into())]),
        ];
        let h = page("report", &rows, &runs);
        assert!(h.contains("<td>X &gt; Z &gt; Y</td>"));
        assert_eq!(h.matches("<svg width=\"10\">").count(), 2);
        assert!(!h.contains("http") && !h.contains("<?xml"));
        assert!(h.contains("<td class=\"missing\">b: no such figure</td>"));
        assert!(h.contains("<td class=\"missing\">a: no such figure</td>"));
    }
}
