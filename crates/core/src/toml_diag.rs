//! Where a TOML input file is wrong: the dotted key (`body[1].size_mm`) or the line and column of a
//! parse or type error, for the typed errors of the crates that read TOML (the plate case file,
//! the FEA job file). One place, so every file format says "which key, what is wrong" the same way.

/// A problem in a TOML file, located.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TomlProblem {
    /// The dotted path of the key at fault (`plate.width_mm`, `body[1].size_mm`), when known.
    pub key: Option<String>,
    /// Line (1-based) of the error's start.
    pub line: usize,
    /// Column (1-based, in characters) of the error's start.
    pub column: usize,
    /// What is wrong, on one line, in plain words (`expected a number`, `unknown key (...)`).
    pub message: String,
}

impl TomlProblem {
    /// `line L, column C: message` (for errors without a key).
    pub fn at_line(&self) -> String {
        format!("line {}, column {}: {}", self.line, self.column, self.message)
    }
}

/// `s` with its whitespace runs (newlines included) collapsed to single spaces.
pub fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Line and column (both 1-based, the column in characters) of byte `offset` in `src`; an offset
/// inside a multi-byte character or past the end is moved back to the character's start or the end.
pub fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(src.len());
    while offset > 0 && !src.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &src[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map(|l| l.chars().count()).unwrap_or(0) + 1;
    (line, col)
}

/// The dotted path (`body[1].size_mm`) of the key whose key or value span holds byte `offset`,
/// the most specific (smallest span) when several do. Every table and array is searched: a
/// `[table]` header's span does not cover its body.
pub fn key_at(table: &toml::de::DeTable<'_>, offset: usize) -> Option<String> {
    type Best = Option<(usize, String)>;
    fn consider(span: std::ops::Range<usize>, path: &str, offset: usize, best: &mut Best) {
        if span.contains(&offset) && best.as_ref().is_none_or(|(l, _)| span.end - span.start < *l) {
            *best = Some((span.end - span.start, path.to_string()));
        }
    }
    fn visit(v: &toml::Spanned<toml::de::DeValue<'_>>, path: &str, offset: usize, best: &mut Best) {
        consider(v.span(), path, offset, best);
        match v.get_ref() {
            toml::de::DeValue::Table(t) => walk(t, path, offset, best),
            toml::de::DeValue::Array(a) => {
                for (i, item) in a.iter().enumerate() {
                    visit(item, &format!("{path}[{i}]"), offset, best);
                }
            }
            _ => {}
        }
    }
    fn walk(t: &toml::de::DeTable<'_>, prefix: &str, offset: usize, best: &mut Best) {
        for (k, v) in t.iter() {
            let path =
                if prefix.is_empty() { k.get_ref().to_string() } else { format!("{prefix}.{}", k.get_ref()) };
            consider(k.span(), &path, offset, best);
            visit(v, &path, offset, best);
        }
    }
    let mut best = None;
    walk(table, "", offset, &mut best);
    best.map(|(_, p)| p)
}

/// Locates a serde error from deserialising the parsed document `doc` of `src`: the key it is
/// about (serde's "unknown field `x`" becomes key `table.x` with message `unknown key (expected
/// one of ...)`), and serde's Rust type names become plain words.
pub fn locate_serde_error(src: &str, doc: &toml::de::DeTable<'_>, e: &toml::de::Error) -> TomlProblem {
    let msg = one_line(e.message())
        .replace("expected f64", "expected a number")
        .replace("expected i64", "expected an integer");
    let span = e.span();
    let (line, column) = span.as_ref().map(|s| line_col(src, s.start)).unwrap_or((1, 1));
    let key = span.as_ref().and_then(|s| key_at(doc, s.start));
    if let Some(rest) = msg.strip_prefix("unknown field `") {
        let (name, tail) = rest.split_once('`').unwrap_or((rest, ""));
        let expected = tail.trim_start_matches(',').trim();
        // The span is on the unknown key itself or on the table holding it.
        let full = match key.as_deref() {
            Some(k) if k == name || k.ends_with(&format!(".{name}")) => k.to_string(),
            Some(k) => format!("{k}.{name}"),
            None => name.to_string(),
        };
        return TomlProblem { key: Some(full), line, column, message: format!("unknown key ({expected})") };
    }
    TomlProblem { key, line, column, message: msg }
}

/// Locates a TOML syntax error (from parsing, before any key exists).
pub fn locate_syntax_error(src: &str, e: &toml::de::Error) -> TomlProblem {
    let (line, column) = e.span().map(|s| line_col(src, s.start)).unwrap_or((1, 1));
    TomlProblem { key: None, line, column, message: one_line(e.message()) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_count_characters() {
        assert_eq!(line_col("ab\ncd", 0), (1, 1));
        assert_eq!(line_col("ab\ncd", 4), (2, 2));
        assert_eq!(line_col("é\nx", 1), (1, 1));
        assert_eq!(line_col("ab", 99), (1, 3));
    }

    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Body {
        size_mm: f64,
    }
    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Doc {
        body: Vec<Body>,
    }

    fn problem(src: &str) -> TomlProblem {
        let doc = toml::de::DeTable::parse(src).unwrap();
        let e = toml::from_str::<Doc>(src).unwrap_err();
        locate_serde_error(src, doc.get_ref(), &e)
    }

    #[test]
    fn serde_errors_name_the_dotted_key() {
        let p = problem("[[body]]\nsize_mm = 1.0\n[[body]]\nsize_mm = \"big\"\n");
        assert_eq!(p.key.as_deref(), Some("body[1].size_mm"), "{p:?}");
        assert_eq!(p.line, 4);
        assert!(p.message.contains("expected a number"), "{p:?}");
        let p = problem("[[body]]\nsize_mm = 1.0\ncolour = 2\n");
        assert_eq!(p.key.as_deref(), Some("body[0].colour"), "{p:?}");
        assert!(p.message.starts_with("unknown key (expected"), "{p:?}");
    }
}
