//! Tabulated reports: the rows of a measurement or a bite certificate as CSV and as a
//! self-contained HTML page (tables, renders referenced beside it, provenance).
//!
//! The HTML is plain, dependency-free markup (no scripts), so it opens in any browser, prints, and
//! can be archived with the model; the renders are PNG files in the same folder, referenced by
//! relative name.

use jawcad_core::xml_escape;
use serde::Serialize;

/// One row: a name, a value already formatted with its precision, and the unit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Row {
    /// What it is ("inter-canine width").
    pub name: String,
    /// The value as text (numbers with a fixed number of decimals).
    pub value: String,
    /// Its unit ("mm", "°", "" for counts and verdicts).
    pub unit: String,
}

impl Row {
    /// A numeric row with `decimals` decimals.
    pub fn number(name: impl Into<String>, value: f64, decimals: usize, unit: &str) -> Row {
        Row { name: name.into(), value: format!("{value:.decimals$}"), unit: unit.to_string() }
    }

    /// A text row (verdicts, counts, names).
    pub fn text(name: impl Into<String>, value: impl Into<String>) -> Row {
        Row { name: name.into(), value: value.into(), unit: String::new() }
    }
}

/// A titled table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Table {
    /// The table's title.
    pub title: String,
    /// Its rows, in order.
    pub rows: Vec<Row>,
}

/// A picture shown in the HTML report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Figure {
    /// The PNG's file name, relative to the HTML file.
    pub file: String,
    /// Its caption.
    pub caption: String,
}

/// The CSV of tables: `table,name,value,unit`, one header line, fields quoted where needed.
pub fn to_csv(tables: &[Table]) -> String {
    let mut s = String::from("table,name,value,unit\n");
    for t in tables {
        for r in &t.rows {
            s.push_str(&format!(
                "{},{},{},{}\n",
                csv_field(&t.title),
                csv_field(&r.name),
                csv_field(&r.value),
                csv_field(&r.unit)
            ));
        }
    }
    s
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The HTML page: the title, the tables, the figures and the provenance (pretty JSON).
pub fn to_html(title: &str, tables: &[Table], figures: &[Figure], provenance_json: &str) -> String {
    let mut s = String::new();
    s.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    s.push_str(&format!("<title>{}</title>\n", xml_escape(title)));
    s.push_str(
        "<style>body{font-family:sans-serif;margin:2em;max-width:70em}table{border-collapse:collapse;margin:1em 0}\
         th,td{border:1px solid #bbb;padding:0.3em 0.8em}td.v{text-align:right;font-variant-numeric:tabular-nums}\
         th{background:#eee}figure{display:inline-block;margin:0.5em}img{max-width:34em;border:1px solid #ccc}\
         pre{background:#f6f6f6;padding:1em;overflow-x:auto;font-size:0.8em}</style>\n",
    );
    s.push_str("</head>\n<body>\n");
    s.push_str(&format!("<h1>{}</h1>\n", xml_escape(title)));
    for t in tables {
        s.push_str(&format!(
            "<h2>{}</h2>\n<table>\n<tr><th>measure</th><th>value</th><th>unit</th></tr>\n",
            xml_escape(&t.title)
        ));
        for r in &t.rows {
            s.push_str(&format!(
                "<tr><td>{}</td><td class=\"v\">{}</td><td>{}</td></tr>\n",
                xml_escape(&r.name),
                xml_escape(&r.value),
                xml_escape(&r.unit)
            ));
        }
        s.push_str("</table>\n");
    }
    if !figures.is_empty() {
        s.push_str("<h2>Renders</h2>\n");
        for f in figures {
            s.push_str(&format!(
                "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>\n",
                xml_escape(&f.file),
                xml_escape(&f.caption),
                xml_escape(&f.caption)
            ));
        }
    }
    s.push_str("<h2>Provenance</h2>\n<pre>");
    s.push_str(&xml_escape(provenance_json));
    s.push_str("</pre>\n</body>\n</html>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_quotes_and_html_escapes() {
        let t = Table {
            title: "widths".into(),
            rows: vec![Row::number("tooth 11, mesiodistal", 8.5, 2, "mm"), Row::text("verdict", "<ok>")],
        };
        let csv = to_csv(std::slice::from_ref(&t));
        assert_eq!(
            csv,
            "table,name,value,unit\nwidths,\"tooth 11, mesiodistal\",8.50,mm\nwidths,verdict,<ok>,\n"
        );
        let html = to_html("a & b", &[t], &[], "{\"v\": 1}");
        assert!(html.contains("<title>a &amp; b</title>"));
        assert!(html.contains("&lt;ok&gt;"));
        assert!(html.contains("{&quot;v&quot;: 1}"));
    }
}
