//! The README's generated sections (parameter tables, topics table) match the code.

use feed_system_tests::readme;

#[test]
fn readme_tables_are_up_to_date() {
    let path = feed_system_tests::workspace_root().join("README.md");
    let old = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let rendered = readme::render(&old, &readme::sections()).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        rendered.changed.is_empty(),
        "{} is out of date (sections: {}{}); run `cargo run -p feed_system_tests --bin readme_tables` to rewrite them.\n\
         Diff (- README now, + generated):\n{}",
        path.display(),
        rendered.changed.join(", "),
        if rendered.appended.is_empty() { String::new() } else { format!("; markers missing for: {}", rendered.appended.join(", ")) },
        readme::diff(&old, &rendered.text)
    );
}
