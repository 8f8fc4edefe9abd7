//! The code's structure as a test: inside each crate no two modules import each other,
//! directly or through others; and the runtime's layers (protocol, transport, roles, the run's
//! definition) and the crates above them only ever depend downwards.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// Every crate of the project: its directory and the inhand crates it depends on (not its
/// dev-dependencies: tests and benches may sit above what they test).
fn crates() -> BTreeMap<String, (PathBuf, BTreeSet<String>)> {
    let root = workspace();
    let mut dirs = vec![root.join("bridge-pybullet/controller-py")];
    let members = std::fs::read_to_string(root.join("Cargo.toml")).unwrap();
    let list = members.split("members = [").nth(1).unwrap().split(']').next().unwrap();
    dirs.extend(list.split(',').map(|m| root.join(m.trim().trim_matches('"'))));
    dirs.into_iter()
        .map(|dir| {
            let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
            let name = manifest.lines().find_map(|l| l.strip_prefix("name = ")).unwrap().trim_matches('"').to_string();
            let dependencies = manifest.split("[dependencies]").nth(1).unwrap_or("").split("\n[").next().unwrap();
            let deps = dependencies
                .lines()
                .filter_map(|l| l.split([' ', '=', '.']).next())
                .filter(|d| d.starts_with("inhand-"))
                .map(str::to_string)
                .collect();
            (name, (dir, deps))
        })
        .collect()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The top-level module a source file of `src` belongs to (`None`: the crate root).
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let relative = file.strip_prefix(src).unwrap();
    let first = relative.components().next()?.as_os_str().to_str()?.trim_end_matches(".rs").to_string();
    (!matches!(first.as_str(), "lib" | "main")).then_some(first)
}

/// Module → the crate's other top-level modules its code (not its comments) names.
fn module_graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for file in files {
        let Some(module) = module_of(src, &file) else { continue };
        let text = std::fs::read_to_string(&file).unwrap();
        let uses = graph.entry(module.clone()).or_default();
        for line in text.lines().map(str::trim).filter(|l| !l.starts_with("//")) {
            for (i, _) in line.match_indices("crate::") {
                // `$crate::` in a macro, or a path of another crate (`inhand_crate::`), is not ours.
                if line[..i].ends_with(|c: char| c == '$' || c == '_' || c.is_alphanumeric()) {
                    continue;
                }
                let target: String =
                    line[i + "crate::".len()..].chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
                if !target.is_empty() && target != module {
                    uses.insert(target);
                }
            }
        }
    }
    let modules: BTreeSet<String> = graph.keys().cloned().collect();
    for uses in graph.values_mut() {
        uses.retain(|m| modules.contains(m));
    }
    graph
}

/// A circle of the graph, if it has one.
fn circle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        node: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(start) = path.iter().position(|n| n == node) {
            let mut found = path[start..].to_vec();
            found.push(node.to_string());
            return Some(found);
        }
        if done.contains(node) {
            return None;
        }
        path.push(node.to_string());
        for next in graph.get(node).into_iter().flatten() {
            if let Some(found) = visit(next, graph, path, done) {
                return Some(found);
            }
        }
        path.pop();
        done.insert(node.to_string());
        None
    }
    let mut done = BTreeSet::new();
    graph.keys().find_map(|n| visit(n, graph, &mut Vec::new(), &mut done))
}

#[test]
fn no_two_modules_of_a_crate_import_each_other_directly_or_through_others() {
    for (name, (dir, _)) in crates() {
        let graph = module_graph(&dir.join("src"));
        if let Some(found) = circle(&graph) {
            panic!("{name}: modules import each other in a circle: {}", found.join(" → "));
        }
    }
}

#[test]
fn the_circle_finder_finds_a_circle() {
    let graph: BTreeMap<String, BTreeSet<String>> = [
        ("a".to_string(), BTreeSet::from(["b".to_string()])),
        ("b".to_string(), BTreeSet::from(["c".to_string()])),
        ("c".to_string(), BTreeSet::from(["a".to_string()])),
    ]
    .into();
    assert_eq!(circle(&graph).unwrap(), ["a", "b", "c", "a"]);
    let line: BTreeMap<String, BTreeSet<String>> = [("a".to_string(), BTreeSet::from(["b".to_string()]))].into();
    assert_eq!(circle(&line), None);
}

/// The layers, lowest first; a crate may depend only on crates of lower layers.
const LAYERS: &[&[&str]] = &[
    &["inhand-frames"],
    &["inhand-model", "inhand-protocol"],
    &["inhand-transport", "inhand-controller", "inhand-metrics", "inhand-picture"],
    &["inhand-roles"],
    &["inhand-runtime", "inhand-engine"],
    &[
        "inhand-noise",
        "inhand-recorder",
        "inhand-controller-process",
        "inhand-export",
        "inhand-sim-rapier",
        "inhand-sim-mujoco",
    ],
    &["inhand-launcher", "inhand-controller-py"],
    &["inhand-studies"],
    &["inhand-cli"],
    &["inhand-tests"],
];

fn layer(name: &str) -> usize {
    LAYERS.iter().position(|l| l.contains(&name)).unwrap_or_else(|| panic!("{name} is in no layer: add it to LAYERS"))
}

#[test]
fn every_crate_depends_only_on_lower_layers() {
    let crates = crates();
    for (name, (_, deps)) in &crates {
        for dep in deps {
            assert!(
                layer(dep) < layer(name),
                "{name} (layer {}) depends on {dep} (layer {}): an arrow up or sideways",
                layer(name),
                layer(dep)
            );
        }
    }
    // The runtime's own layers, as the crates say.
    assert_eq!(crates["inhand-protocol"].1, BTreeSet::from(["inhand-frames".to_string()]));
    assert!(!crates["inhand-transport"].1.iter().any(|d| d == "inhand-roles" || d == "inhand-runtime"));
    assert!(!crates["inhand-roles"].1.contains("inhand-runtime"));
}
