//! Rewrites the README's generated sections in place: the parameter tables of feed_controller,
//! feed_plant_sim and feed_recorder (`PARAMS.markdown()`) and the topics table. A section whose
//! markers are missing is appended at the end.
//!
//! `cargo run -p feed_system_tests --bin readme_tables [README]` (default: the workspace README.md).

use feed_system_tests::readme;

fn main() {
    let path = std::env::args_os()
        .nth(1)
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| feed_system_tests::workspace_root().join("README.md"));
    let old = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
        Err(e) => {
            eprintln!("readme_tables: cannot read {}: {e}", path.display());
            std::process::exit(1);
        }
    };
    let rendered = match readme::render(&old, &readme::sections()) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("readme_tables: {}: {e}", path.display());
            std::process::exit(1);
        }
    };
    if rendered.text == old {
        println!("readme_tables: {} is up to date", path.display());
        return;
    }
    if let Err(e) = std::fs::write(&path, &rendered.text) {
        eprintln!("readme_tables: cannot write {}: {e}", path.display());
        std::process::exit(1);
    }
    for key in &rendered.changed {
        let how = if rendered.appended.contains(key) { "appended (markers were missing)" } else { "updated" };
        println!("readme_tables: {}: section '{key}' {how}", path.display());
    }
}
