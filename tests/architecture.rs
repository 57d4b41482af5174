//! The architecture invariants ARCHITECTURE.md names, held by reading the sources: no circle
//! of modules inside a crate, unsafe code only at the listed sites and each with its SAFETY
//! comment, and a compiler that depends on neither Cranelift nor the runtime.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

/// Every `.rs` file under a directory, sorted.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).expect("a source directory") {
            let path = entry.expect("an entry").path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

/// A line's code, without a line comment (doc comments included).
fn code_of(line: &str) -> &str {
    line.split("//").next().unwrap_or("")
}

/// A line's code with the contents of its string literals dropped, so that `"unsafe"` in a
/// message is not code and `unsafe extern "C"` is.
fn outside_strings(code: &str) -> String {
    code.split('"').step_by(2).collect::<Vec<_>>().join("\"\"")
}

/// The crate's top-level modules (a file or a directory under `src/`, not the root) and the
/// others each refers to by a `crate::` path.
fn module_graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let module_of = |path: &Path| -> Option<String> {
        let relative = path.strip_prefix(src).ok()?;
        let first = relative.components().next()?.as_os_str().to_str()?;
        let name = first.strip_suffix(".rs").unwrap_or(first);
        (!matches!(name, "lib" | "main")).then(|| name.to_owned())
    };
    let files = rust_files(src);
    let mut graph: BTreeMap<String, BTreeSet<String>> = files
        .iter()
        .filter_map(|f| module_of(f))
        .map(|m| (m, BTreeSet::new()))
        .collect();
    let modules: BTreeSet<String> = graph.keys().cloned().collect();
    for file in &files {
        let Some(module) = module_of(file) else {
            continue;
        };
        let text = std::fs::read_to_string(file).expect("a source file");
        for line in text.lines() {
            let code = code_of(line);
            for (at, _) in code.match_indices("crate::") {
                let rest = &code[at + "crate::".len()..];
                let name: String = rest
                    .chars()
                    .take_while(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || *c == '_')
                    .collect();
                if name != module && modules.contains(&name) {
                    graph.entry(module.clone()).or_default().insert(name);
                }
            }
        }
    }
    graph
}

/// A circle in a graph, as the modules along it, if there is one.
fn circle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    // Depth-first, with the path on a stack: a neighbour on the path closes a circle.
    fn visit(
        node: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(start) = path.iter().position(|n| n == node) {
            let mut found = path[start..].to_vec();
            found.push(node.to_owned());
            return Some(found);
        }
        if done.contains(node) {
            return None;
        }
        path.push(node.to_owned());
        for next in graph.get(node).into_iter().flatten() {
            if let Some(found) = visit(next, graph, path, done) {
                return Some(found);
            }
        }
        path.pop();
        done.insert(node.to_owned());
        None
    }
    let mut done = BTreeSet::new();
    graph
        .keys()
        .find_map(|node| visit(node, graph, &mut Vec::new(), &mut done))
}

#[test]
fn no_circle_of_modules_in_any_crate() {
    for krate in [
        "design", "eval", "runtime", "cli", "macros", "firmware", "bench", "python",
    ] {
        let graph = module_graph(&root().join(krate).join("src"));
        assert!(
            circle(&graph).is_none(),
            "{krate}: the modules {:?} refer to each other in a circle",
            circle(&graph)
        );
    }
}

#[test]
fn the_circle_check_finds_a_circle() {
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    graph.entry("a".into()).or_default().insert("b".into());
    graph.entry("b".into()).or_default().insert("c".into());
    graph.entry("c".into()).or_default().insert("a".into());
    assert_eq!(
        circle(&graph),
        Some(vec!["a".into(), "b".into(), "c".into(), "a".into()])
    );
    graph.get_mut("c").expect("c").clear();
    assert_eq!(circle(&graph), None);
}

/// The files that may hold unsafe code, each for the reason ARCHITECTURE.md gives.
const UNSAFE_SITES: [&str; 4] = [
    "eval/src/jit.rs",
    "firmware/src/lib.rs",
    "bench/src/casadi.rs",
    "bench/src/generated_c.rs",
];

#[test]
fn unsafe_code_lives_only_at_the_listed_sites_each_with_its_safety_comment() {
    let mut found = BTreeSet::new();
    for krate in [
        "src",
        "macros",
        "design",
        "eval",
        "runtime",
        "cli",
        "firmware",
        "bench",
        "lint-clean",
        "python",
    ] {
        for file in rust_files(&root().join(krate)) {
            let relative = file
                .strip_prefix(root())
                .expect("inside the workspace")
                .to_string_lossy()
                .replace('\\', "/");
            if relative.contains("/target/") {
                continue;
            }
            let text = std::fs::read_to_string(&file).expect("a source file");
            let lines: Vec<&str> = text.lines().collect();
            for (i, line) in lines.iter().enumerate() {
                let code = outside_strings(code_of(line));
                if !code.contains("unsafe") {
                    continue;
                }
                found.insert(relative.clone());
                // Every unsafe block, attribute and foreign block says why it is sound.
                let reasoned = lines[i.saturating_sub(6)..=i]
                    .iter()
                    .any(|l| l.contains("SAFETY:"));
                let declaration = code.trim_start().starts_with("type ")
                    || code.contains("#![allow(unsafe_code)]")
                    || code.contains("#[allow(unsafe_code)]");
                assert!(
                    reasoned || declaration,
                    "{relative}:{}: unsafe code without a `SAFETY:` comment above it",
                    i + 1
                );
            }
        }
    }
    let allowed: BTreeSet<String> = UNSAFE_SITES.iter().map(|s| (*s).to_owned()).collect();
    assert_eq!(
        found, allowed,
        "the files with unsafe code are the listed sites"
    );
}

/// The compiler (what the attribute builds) needs neither the evaluator's native code nor
/// the runtime: its `[dependencies]` name neither.
#[test]
fn the_compiler_depends_on_neither_cranelift_nor_the_runtime() {
    let manifest = std::fs::read_to_string(root().join("design/Cargo.toml")).expect("manifest");
    let manifest: toml::Table = toml::from_str(&manifest).expect("TOML");
    let dependencies = manifest["dependencies"].as_table().expect("a table");
    for name in dependencies.keys() {
        assert!(
            !name.starts_with("cranelift") && name != "backstep-runtime" && name != "backstep-eval",
            "backstep-design depends on {name}"
        );
    }
}
