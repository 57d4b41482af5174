//! The architecture invariants ARCHITECTURE.md names, held by reading the sources: no circle
//! of modules inside a crate, unsafe code only at the listed sites and each with its SAFETY
//! comment, a compiler that depends on neither Cranelift nor the runtime, a Python extension
//! and a workflow library that link no command-line parser, no function over 80 lines
//! outside tests, and ARCHITECTURE.md's module lists the crates' own `mod` lines.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

/// The workspace's member crates, by directory, as the root manifest lists them.
fn members() -> Vec<String> {
    let manifest = std::fs::read_to_string(root().join("Cargo.toml")).expect("manifest");
    let manifest: toml::Table = toml::from_str(&manifest).expect("TOML");
    manifest["workspace"]["members"]
        .as_array()
        .expect("a list")
        .iter()
        .map(|m| m.as_str().expect("a path").to_owned())
        .collect()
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
    for krate in members() {
        let graph = module_graph(&root().join(&krate).join("src"));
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
const UNSAFE_SITES: [&str; 5] = [
    "eval/src/jit.rs",
    "firmware/src/lib.rs",
    "bench/src/casadi.rs",
    "bench/src/casadi_block.rs",
    "bench/src/generated_c.rs",
];

#[test]
fn unsafe_code_lives_only_at_the_listed_sites_each_with_its_safety_comment() {
    let mut found = BTreeSet::new();
    for krate in members().into_iter().chain(["src".to_owned()]) {
        for file in rust_files(&root().join(&krate)) {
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
                // A type alias of an unsafe fn pointer declares, it runs nothing.
                let alias = code.trim_start();
                let alias = alias.strip_prefix("pub(crate) ").unwrap_or(alias);
                let declaration = alias.starts_with("type ")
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

/// The workspace crates a crate depends on (normal dependencies), by directory, and every
/// other crate it names, by name.
fn dependencies(dir: &str) -> (Vec<String>, Vec<String>) {
    let manifest = std::fs::read_to_string(root().join(dir).join("Cargo.toml")).expect("manifest");
    let manifest: toml::Table = toml::from_str(&manifest).expect("TOML");
    let Some(table) = manifest.get("dependencies").and_then(|d| d.as_table()) else {
        return (Vec::new(), Vec::new());
    };
    let (mut ours, mut theirs) = (Vec::new(), Vec::new());
    for name in table.keys() {
        match name.strip_prefix("backstep-") {
            Some(crate_name) => ours.push(crate_name.to_owned()),
            None if name == "backstep" => ours.push("src".to_owned()),
            None => theirs.push(name.clone()),
        }
    }
    (ours, theirs)
}

/// Every crate `dir` links, its own and through the workspace's crates.
fn links(dir: &str) -> BTreeSet<String> {
    let mut linked = BTreeSet::new();
    let mut stack = vec![dir.to_owned()];
    let mut seen = BTreeSet::new();
    while let Some(dir) = stack.pop() {
        if !seen.insert(dir.clone()) || !root().join(&dir).join("Cargo.toml").exists() {
            continue;
        }
        let (ours, theirs) = dependencies(&dir);
        linked.extend(theirs);
        stack.extend(ours);
    }
    linked
}

/// The command line is the CLI's alone: the workflows' library and the Python extension
/// link no argument parser (and the library draws nothing it does not have to).
#[test]
fn neither_the_workflows_nor_the_python_extension_link_clap() {
    for dir in ["studio", "certify", "python"] {
        let linked = links(dir);
        assert!(!linked.contains("clap"), "{dir} links clap: {linked:?}");
    }
    assert!(
        links("cli").contains("clap"),
        "the manifest walk finds clap where it is"
    );
}

/// A line's code for counting braces: no line comment, no string or character literal.
fn braces_of(line: &str) -> (usize, usize) {
    let code = outside_strings(code_of(line));
    let mut opens = 0;
    let mut closes = 0;
    let mut chars = code.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            // A character literal: '{' or '}' (a lifetime has no closing quote after one
            // character, and is passed over with the rest).
            '\'' => {
                let mut ahead = chars.clone();
                if let (Some(_), Some('\'')) = (ahead.next(), ahead.next()) {
                    chars.next();
                    chars.next();
                }
            }
            '{' => opens += 1,
            '}' => closes += 1,
            _ => {}
        }
    }
    (opens, closes)
}

/// Every function of a source file outside its `#[cfg(test)]` modules, with its length in
/// lines from its `fn` line to its closing brace.
fn function_lengths(text: &str) -> Vec<(String, usize, usize)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut found = Vec::new();
    let mut i = 0;
    let mut test_next = false;
    while i < lines.len() {
        let trimmed = lines[i].trim();
        if trimmed.starts_with("#[cfg(test)]") {
            test_next = true;
        } else if test_next && trimmed.starts_with("mod ") && trimmed.ends_with('{') {
            // Skip the test module whole.
            let mut depth = 0i64;
            loop {
                let (open, close) = braces_of(lines[i]);
                depth += open as i64 - close as i64;
                i += 1;
                if depth <= 0 || i >= lines.len() {
                    break;
                }
            }
            test_next = false;
            continue;
        } else if !trimmed.is_empty() && !trimmed.starts_with("#[") {
            test_next = false;
        }
        if let Some(name) = function_name(trimmed) {
            let start = i;
            let mut depth = 0i64;
            let mut opened = false;
            while i < lines.len() {
                let (open, close) = braces_of(lines[i]);
                depth += open as i64 - close as i64;
                opened |= open > 0;
                // A declaration without a body (a trait's) ends at its semicolon.
                if !opened && code_of(lines[i]).trim_end().ends_with(';') {
                    break;
                }
                if opened && depth <= 0 {
                    break;
                }
                i += 1;
            }
            if opened {
                found.push((name, start + 1, i - start + 1));
            }
        }
        i += 1;
    }
    found
}

/// The name of the function a line declares, if it declares one.
fn function_name(line: &str) -> Option<String> {
    let mut words = line.split_whitespace().peekable();
    while let Some(&word) = words.peek() {
        let qualifier = word.starts_with("pub")
            || matches!(
                word,
                "const" | "async" | "unsafe" | "extern" | "\"C\"" | "default"
            );
        if !qualifier {
            break;
        }
        words.next();
    }
    if words.next()? != "fn" {
        return None;
    }
    let name: String = words
        .next()?
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect();
    (!name.is_empty()).then_some(name)
}

/// The limit on a function's length outside tests: a function longer than this is split
/// into its phases.
const MAX_FUNCTION_LINES: usize = 80;

#[test]
fn no_function_is_over_80_lines_outside_tests() {
    let mut long = Vec::new();
    for krate in members().into_iter().chain(["src".to_owned()]) {
        let src = if krate == "src" {
            root().join("src")
        } else {
            root().join(&krate).join("src")
        };
        for file in rust_files(&src) {
            let text = std::fs::read_to_string(&file).expect("a source file");
            for (name, line, length) in function_lengths(&text) {
                if length > MAX_FUNCTION_LINES {
                    let relative = file.strip_prefix(root()).expect("inside").display();
                    long.push(format!("{relative}:{line} {name}: {length} lines"));
                }
            }
        }
    }
    assert!(
        long.is_empty(),
        "functions over {MAX_FUNCTION_LINES} lines (split each into its phases):\n{}",
        long.join("\n")
    );
}

#[test]
fn the_length_check_measures_functions() {
    let text = "fn short() {\n    let x = '{';\n}\n\npub(crate) fn long() {\n    a();\n    b();\n}\n\ntrait T {\n    fn declared(&self);\n}\n#[cfg(test)]\nmod tests {\n    fn hidden() {\n    }\n}\n";
    assert_eq!(
        function_lengths(text),
        vec![("short".to_owned(), 1, 3), ("long".to_owned(), 5, 4)]
    );
}

/// The modules a crate declares at its root (`mod name;` in lib.rs or main.rs).
fn root_modules(krate: &str) -> Vec<String> {
    let src = root().join(krate).join("src");
    let root_file = ["lib.rs", "main.rs"]
        .iter()
        .map(|f| src.join(f))
        .find(|p| p.exists())
        .expect("a crate root");
    let text = std::fs::read_to_string(root_file).expect("a source file");
    text.lines()
        .filter_map(|line| {
            let code = code_of(line).trim();
            let code = code.strip_prefix("pub ").unwrap_or(code);
            let code = code.strip_prefix("pub(crate) ").unwrap_or(code);
            let name = code.strip_prefix("mod ")?.strip_suffix(';')?;
            Some(name.trim().to_owned())
        })
        .collect()
}

/// ARCHITECTURE.md's section on a crate: from its `## <package name>` heading to the next
/// `## ` heading.
fn architecture_section(package: &str) -> Option<String> {
    let text = std::fs::read_to_string(root().join("ARCHITECTURE.md")).expect("ARCHITECTURE.md");
    let heading = format!("## {package}");
    let start = text.lines().position(|l| {
        l.starts_with(&heading) && l[heading.len()..].starts_with([' ', ',', '(']) || l == heading
    })?;
    let section: Vec<&str> = text
        .lines()
        .skip(start + 1)
        .take_while(|l| !l.starts_with("## "))
        .collect();
    Some(section.join("\n"))
}

/// The package name of a member crate.
fn package_name(krate: &str) -> String {
    let manifest =
        std::fs::read_to_string(root().join(krate).join("Cargo.toml")).expect("manifest");
    let manifest: toml::Table = toml::from_str(&manifest).expect("TOML");
    manifest["package"]["name"]
        .as_str()
        .expect("a name")
        .to_owned()
}

/// Every module a library crate declares at its root is named in its section of
/// ARCHITECTURE.md (as `name.rs` or `name/`), and every module file the section names
/// exists: the architecture's module lists are the code's.
#[test]
fn architecture_md_lists_the_modules_of_every_crate() {
    for krate in ["design", "eval", "certify", "runtime", "studio", "fmu"] {
        let package = package_name(krate);
        let section = architecture_section(&package)
            .unwrap_or_else(|| panic!("ARCHITECTURE.md has no section `## {package}`"));
        let modules = root_modules(krate);
        for module in &modules {
            let named = section.contains(&format!("`{module}.rs`"))
                || section.contains(&format!("`{module}/`"));
            assert!(
                named,
                "ARCHITECTURE.md's section on {package} does not name its module `{module}`"
            );
        }
        let src = root().join(krate).join("src");
        for word in section.split('`').skip(1).step_by(2) {
            let Some(stem) = word.strip_suffix(".rs").or_else(|| word.strip_suffix('/')) else {
                continue;
            };
            if stem.contains(' ') || stem.contains("::") {
                continue;
            }
            let exists =
                src.join(word).exists() || rust_files(&src).iter().any(|f| f.ends_with(word));
            assert!(
                exists,
                "ARCHITECTURE.md's section on {package} names `{word}`, which {krate}/src does not hold"
            );
        }
    }
}
