//! The catalogue of bad input (docs/cli.md, "Bad input lawine recognises"):
//! one case per class, each run by `lawine run` (one-line error naming the
//! file, nothing written: no Outputs/ folder, nothing outside either) and by
//! `lawine run --check` (the same problem in its list). The docs must list
//! every class of this table, and the table every class of the docs.
//!
//! Also here: the plausibility warnings, containment (symbolic links and
//! names that point out of the avalanche directory) and the report that loads
//! nothing from the network.
//!
//! The cases are in one file per family of inputs (`config.rs`, `avadir.rs`, `dem.rs`,
//! `release.rs`), the helpers that write the avalanche directory in `inputs.rs`.

use inputs::*;
use lawine::check::check_dir;
use lawine::run::run_dir;
use lawine::RunOpts;
use std::path::{Path, PathBuf};

/// A bad-input class: its name (as in docs/cli.md), how to make it from a
/// valid directory (`root` is the temporary folder that holds `ava/`), the
/// options of the run, and the fragments its one-line message must contain.
pub(crate) struct Case {
    pub(crate) class: &'static str,
    pub(crate) make: fn(&Path, &Path) -> RunOpts,
    pub(crate) want: &'static [&'static str],
}

macro_rules! case {
    ($class:expr, |$d:ident, $root:ident| $body:expr, [$($w:expr),* $(,)?]) => {
        Case { class: $class, make: |$d: &Path, $root: &Path| { let _ = (&$d, &$root); $body }, want: &[$($w),*] }
    };
}

// (after the macro: the family modules use it)
mod avadir;
mod config;
mod dem;
mod inputs;
mod release;

fn cases() -> Vec<Case> {
    [config::cases(), avadir::cases(), dem::cases(), release::cases()]
        .into_iter()
        .flatten()
        .collect()
}

/// Every class: `lawine run` fails with one line holding the fragments and
/// leaves nothing behind; `lawine run --check` lists the problem too.
#[test]
fn every_class_of_bad_input_gets_its_one_line_message_and_nothing_is_written() {
    let mut failures = vec![];
    for c in cases() {
        let t = tempfile::tempdir().unwrap();
        let d = valid_dir(t.path());
        let opts = (c.make)(&d, t.path());
        let before = listing(t.path());
        let e = match run_dir(&d, &opts) {
            Ok(_) => {
                failures.push(format!("{}: ran without error", c.class));
                continue;
            }
            Err(e) => format!("{e:#}"),
        };
        if std::env::var_os("LAWINE_PRINT_CATALOGUE").is_some() {
            eprintln!("CAT\t{}\t{}", c.class, e.replace(&t.path().display().to_string(), ""));
        }
        let mut bad = vec![];
        if e.lines().count() != 1 {
            bad.push("not one line".to_string());
        }
        for w in c.want {
            if !e.contains(w) {
                bad.push(format!("lacks `{w}`"));
            }
        }
        if d.join("Outputs").exists() || listing(t.path()) != before {
            bad.push("something was written".into());
        }
        let rep = check_dir(&d, &opts);
        if !rep.problems.iter().any(|p| p.contains(c.want[0])) {
            bad.push(format!("--check does not list it: {:?}", rep.problems));
        }
        if !bad.is_empty() {
            failures.push(format!("{}: {} — message: {e}", c.class, bad.join(", ")));
        }
    }
    assert!(failures.is_empty(), "{} class(es) fail:\n{}", failures.len(), failures.join("\n"));
}

/// Every file under `root` (to see that a failed run wrote nothing).
fn listing(root: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    let mut dirs = vec![root.to_path_buf()];
    while let Some(d) = dirs.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else { continue };
        for e in rd.filter_map(|e| e.ok()) {
            let p = e.path();
            if std::fs::symlink_metadata(&p).map(|m| m.is_dir()).unwrap_or(false) {
                dirs.push(p.clone());
            }
            out.push(p);
        }
    }
    out.sort();
    out
}

/// The catalogue of docs/cli.md names each class of the table and no other.
#[test]
fn the_catalogue_in_the_docs_lists_every_class() {
    let doc = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/cli.md")).unwrap();
    let sec = doc
        .split("## Bad input lawine recognises")
        .nth(1)
        .expect("docs/cli.md lacks the catalogue");
    let sec = sec.split("\n## ").next().unwrap();
    let doc_classes: Vec<&str> = sec
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| class") && !l.starts_with("|---"))
        .map(|l| l.trim_start_matches("| ").split(" | ").next().unwrap().trim())
        .collect();
    let table: Vec<&str> = cases().iter().map(|c| c.class).collect();
    for c in &table {
        assert!(doc_classes.contains(c), "docs/cli.md lacks the class `{c}`");
    }
    for c in &doc_classes {
        assert!(
            table.contains(c) || WARNINGS.contains(c),
            "docs/cli.md lists `{c}`, which has no case in tests/catalogue.rs"
        );
    }
    assert!(table.len() >= 40, "{} classes", table.len());
}

/// The classes of the catalogue that are warnings (tested below).
const WARNINGS: [&str; 1] = ["release on terrain steeper than 85°"];

/// A cliff under the release: `--check` and `lawine run` warn, naming the feature, the slope and the bound.
#[test]
fn release_on_terrain_steeper_than_85_degrees_is_a_warning() {
    let t = tempfile::tempdir().unwrap();
    let d = valid_dir(t.path());
    let mut g = dem();
    // a 600 m step between columns 11 and 12 (x 55 / 60 m), under the release (x 40..80)
    for j in 0..g.geom.nrows {
        for i in 12..g.geom.ncols {
            let k = g.geom.idx(i, j);
            g.data[k] -= 600.0;
        }
    }
    for v in g.data.iter_mut() {
        *v += 600.0;
    }
    write_dem(&d, &g);
    let rep = check_dir(&d, &quiet());
    assert!(rep.problems.is_empty(), "{:?}", rep.problems);
    let w: Vec<_> = rep.warnings.iter().filter(|w| w.contains("steeper")).collect();
    assert_eq!(w.len(), 1, "{:?}", rep.warnings);
    let w = w[0];
    assert!(
        w.contains("rel.shp")
            && w.contains("feature 0 `slab`")
            && w.contains("steeper than 85°")
            && w.contains("° at x ")
            && !w.contains('\n'),
        "{w}"
    );
    assert!(!d.join("Outputs").exists());
    // the gentle plane gives no such warning
    write_dem(&d, &dem());
    assert!(!check_dir(&d, &quiet()).warnings.iter().any(|w| w.contains("steeper")));
    // the binary prints it as one warning line
    write_dem(&d, &g);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_lawine"))
        .args(["run", "--check"])
        .arg(&d)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.lines().any(|l| l.starts_with("warning: ") && l.contains("steeper than 85°")),
        "{err}"
    );
}

/// Outputs/ (or Outputs/lawine) linked to a folder outside: refused before anything is written there.
#[test]
fn an_outputs_folder_linked_outside_is_refused() {
    let t = tempfile::tempdir().unwrap();
    let d = valid_dir(t.path());
    let elsewhere = t.path().join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    std::os::unix::fs::symlink(&elsewhere, d.join("Outputs")).unwrap();
    let e = match run_dir(&d, &quiet()) {
        Ok(_) => panic!("ran"),
        Err(e) => format!("{e:#}"),
    };
    assert!(
        e.contains("Outputs") && e.contains("points outside the avalanche directory") && e.lines().count() == 1,
        "{e}"
    );
    assert_eq!(std::fs::read_dir(&elsewhere).unwrap().count(), 0, "nothing written outside");
    assert!(check_dir(&d, &quiet()).problems.iter().any(|p| p.contains("points outside")));
    // Outputs/lawine/peakFiles linked outside
    std::fs::remove_file(d.join("Outputs")).unwrap();
    std::fs::create_dir_all(d.join("Outputs/lawine")).unwrap();
    std::os::unix::fs::symlink(&elsewhere, d.join("Outputs/lawine/peakFiles")).unwrap();
    let e = match run_dir(&d, &quiet()) {
        Ok(_) => panic!("ran"),
        Err(e) => format!("{e:#}"),
    };
    assert!(
        e.contains("peakFiles") && e.contains("points outside the avalanche directory"),
        "{e}"
    );
    assert_eq!(std::fs::read_dir(&elsewhere).unwrap().count(), 0, "nothing written outside");
    std::fs::remove_dir_all(d.join("Outputs")).unwrap();
    // a link that stays inside the avalanche directory is fine
    std::fs::create_dir_all(d.join("results")).unwrap();
    std::os::unix::fs::symlink(d.join("results"), d.join("Outputs")).unwrap();
    assert_eq!(run_dir(&d, &set(&["t_end=1"])).map(|o| o.len()).ok(), Some(1));
    assert!(d.join("results/lawine/report.html").is_file());
}

/// The report loads nothing: no src, href or url() to the network or another host.
#[test]
fn the_report_loads_nothing_from_the_network() {
    let t = tempfile::tempdir().unwrap();
    let d = valid_dir(t.path());
    assert!(run_dir(&d, &set(&["t_end=2"])).is_ok());
    let html = std::fs::read_to_string(d.join("Outputs/lawine/report.html")).unwrap();
    let low = html.to_ascii_lowercase();
    let mut refs = vec![];
    for attr in ["src=", "href=", "url(", "@import", "srcset=", "action=", "poster=", "data="] {
        let mut rest = low.as_str();
        while let Some(i) = rest.find(attr) {
            rest = &rest[i + attr.len()..];
            let v = rest.trim_start_matches(['"', '\'', ' ']);
            refs.push(v.chars().take(40).collect::<String>());
        }
    }
    assert!(!refs.is_empty(), "the report has images (data: URIs) and links");
    for r in &refs {
        assert!(
            r.starts_with('#') || r.starts_with("data:") || r.starts_with("plots/") || r.starts_with("peakfiles/"),
            "the report refers to `{r}`"
        );
        assert!(!r.starts_with("//") && !r.contains("://"), "the report loads `{r}`");
    }
    assert!(
        !low.contains("<script") && !low.contains("<iframe") && !low.contains("<link"),
        "no scripts, frames or links"
    );
    // nothing anywhere in it names an http(s) address but the SVG/XML namespaces
    for (i, _) in low.match_indices("http") {
        let s: String = low[i..].chars().take(40).collect();
        assert!(s.starts_with("http://www.w3.org/"), "the report holds `{s}`");
    }
}
