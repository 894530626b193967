//! The README's generated sections.
//!
//! Between marker lines `<!-- BEGIN params feed_controller -->` and `<!-- END params feed_controller -->`
//! (likewise `feed_plant_sim`, `feed_recorder`) the README holds `PARAMS.markdown()` of that node's
//! parameter table; between `<!-- BEGIN topics -->` and `<!-- END topics -->` the topics table of
//! `feed_msgs::topics`, the one definition of the topics the nodes, the tools and the system
//! tests use; between `<!-- BEGIN precision -->` and `<!-- END precision -->` the precision table
//! `feed_sim::precision::markdown()` computes. `readme_tables` (the bin) rewrites the sections in place; the `readme_tables` test
//! fails with a diff when they are stale.

/// One generated section: its marker key (`params feed_controller`, `topics`) and its text.
#[derive(Clone, Debug)]
pub struct Section {
    pub key: String,
    pub body: String,
}

impl Section {
    pub fn begin(&self) -> String {
        format!("<!-- BEGIN {} -->", self.key)
    }
    pub fn end(&self) -> String {
        format!("<!-- END {} -->", self.key)
    }
}

/// Every generated section, from the code.
pub fn sections() -> Vec<Section> {
    let params = |t: &feed_params::ParamTable| Section { key: format!("params {}", t.node), body: t.markdown() };
    vec![
        params(&feed_controller::params::PARAMS),
        params(&feed_plant_sim::PARAMS),
        params(&feed_bag::node::PARAMS),
        Section { key: "topics".into(), body: feed_msgs::topics::markdown() },
        // Computed by feed_sim (≈ 100 runs of 20 s): the figures are the code's, not typed.
        Section { key: "precision".into(), body: feed_sim::precision::markdown() },
    ]
}

/// The result of bringing a README up to date.
#[derive(Debug)]
pub struct Rendered {
    pub text: String,
    /// Sections whose markers were missing (appended at the end of `text`).
    pub appended: Vec<String>,
    /// Sections whose text changed (including the appended ones).
    pub changed: Vec<String>,
}

/// Replaces each section's text between its markers; appends sections whose markers are missing.
/// A BEGIN without its END (or the other way round, or twice) is an error: nothing is guessed.
pub fn render(readme: &str, sections: &[Section]) -> Result<Rendered, String> {
    let mut lines: Vec<String> = readme.lines().map(str::to_string).collect();
    let mut appended = Vec::new();
    let mut changed = Vec::new();
    for s in sections {
        let (begin, end) = (s.begin(), s.end());
        let find = |m: &str| lines.iter().enumerate().filter(|(_, l)| l.trim() == m).map(|(i, _)| i).collect::<Vec<_>>();
        let (b, e) = (find(&begin), find(&end));
        let body: Vec<String> = s.body.lines().map(str::to_string).collect();
        match (b.as_slice(), e.as_slice()) {
            ([], []) => {
                if lines.last().is_some_and(|l| !l.trim().is_empty()) {
                    lines.push(String::new());
                }
                lines.push(begin.clone());
                lines.extend(body);
                lines.push(end.clone());
                appended.push(s.key.clone());
                changed.push(s.key.clone());
            }
            ([b], [e]) if b < e => {
                if lines[b + 1..*e] != body[..] {
                    changed.push(s.key.clone());
                    lines.splice(b + 1..*e, body);
                }
            }
            _ => {
                return Err(format!(
                    "README markers of section '{}' are malformed: '{begin}' on lines {:?}, '{end}' on lines {:?} \
                     (each must appear once, BEGIN before END)",
                    s.key,
                    b.iter().map(|i| i + 1).collect::<Vec<_>>(),
                    e.iter().map(|i| i + 1).collect::<Vec<_>>()
                ))
            }
        }
    }
    let mut text = lines.join("\n");
    if readme.ends_with('\n') || !appended.is_empty() || readme.is_empty() {
        text.push('\n');
    }
    Ok(Rendered { text, appended, changed })
}

/// A line diff (`-` old, `+` new, two lines of context), for failure messages.
pub fn diff(old: &str, new: &str) -> String {
    let a: Vec<&str> = old.lines().collect();
    let b: Vec<&str> = new.lines().collect();
    // LCS table (READMEs are small).
    let mut lcs = vec![vec![0u32; b.len() + 1]; a.len() + 1];
    for i in (0..a.len()).rev() {
        for j in (0..b.len()).rev() {
            lcs[i][j] = if a[i] == b[j] { lcs[i + 1][j + 1] + 1 } else { lcs[i + 1][j].max(lcs[i][j + 1]) };
        }
    }
    let mut ops: Vec<(char, usize, &str)> = Vec::new();
    let (mut i, mut j) = (0, 0);
    while i < a.len() || j < b.len() {
        if i < a.len() && j < b.len() && a[i] == b[j] {
            ops.push((' ', i + 1, a[i]));
            i += 1;
            j += 1;
        } else if j < b.len() && (i == a.len() || lcs[i][j + 1] >= lcs[i + 1][j]) {
            ops.push(('+', i + 1, b[j]));
            j += 1;
        } else {
            ops.push(('-', i + 1, a[i]));
            i += 1;
        }
    }
    let near_change = |k: usize| ops[k.saturating_sub(2)..(k + 3).min(ops.len())].iter().any(|o| o.0 != ' ');
    let mut out = String::new();
    let mut skipped = false;
    for (k, (op, line_no, text)) in ops.iter().enumerate() {
        if *op == ' ' && !near_change(k) {
            skipped = true;
            continue;
        }
        if skipped {
            out.push_str("...\n");
            skipped = false;
        }
        out.push_str(&format!("{op} {line_no:>4} | {text}\n"));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sec(key: &str, body: &str) -> Section {
        Section { key: key.into(), body: body.into() }
    }

    #[test]
    fn replaces_between_markers_and_keeps_the_rest() {
        let readme = "# T\nintro\n<!-- BEGIN topics -->\nold\nolder\n<!-- END topics -->\ntail\n";
        let r = render(readme, &[sec("topics", "| a |\n| b |\n")]).unwrap();
        assert_eq!(r.text, "# T\nintro\n<!-- BEGIN topics -->\n| a |\n| b |\n<!-- END topics -->\ntail\n");
        assert_eq!(r.changed, vec!["topics"]);
        assert!(r.appended.is_empty());
        let again = render(&r.text, &[sec("topics", "| a |\n| b |\n")]).unwrap();
        assert_eq!(again.text, r.text);
        assert!(again.changed.is_empty());
    }

    #[test]
    fn appends_missing_sections_and_refuses_malformed_markers() {
        let r = render("# T\n", &[sec("params x", "| p |\n")]).unwrap();
        assert_eq!(r.text, "# T\n\n<!-- BEGIN params x -->\n| p |\n<!-- END params x -->\n");
        assert_eq!(r.appended, vec!["params x"]);
        assert!(render("<!-- BEGIN topics -->\nx\n", &[sec("topics", "y\n")]).is_err());
        assert!(render("<!-- END topics -->\n<!-- BEGIN topics -->\n", &[sec("topics", "y\n")]).is_err());
    }

    #[test]
    fn diff_marks_changed_lines() {
        let d = diff("a\nb\nc\n", "a\nB\nc\n");
        assert!(d.contains("-    2 | b") && d.contains("+    2 | B"), "{d}");
        assert!(diff("a\n", "a\n").is_empty());
    }
}
