//! The house's structure, held against its code:
//! - no file imports a file that imports it, directly or through others (a circle of
//!   files), in any crate of the workspace;
//! - the README's Layout diagram lists every crate on the floor its dependencies put it.
//!
//! The file graph is read from the source as text: a file A imports a file B when A
//! names an item of B's module by a path (`use crate::a::B;`, `use super::{b, c::D};`,
//! `crate::a::b()`, `child::name` for a module `child` that A declares). A `mod child;`
//! line alone is containment, not an import. A path is taken to the longest module
//! prefix that has a file of its own: `crate::system::Value` is system.rs,
//! `crate::Error` is lib.rs (so a file that names a re-export through lib.rs while lib.rs
//! names that file is a circle: inside a crate, name things where they are defined).
//! Test modules (`#[cfg(test)] mod tests;`) are not rooms of the house.
//!
//! Run alone: `cargo test -p integration-tests --test house`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// The workspace's members, as written in the top Cargo.toml: (folder, manifest).
fn members() -> Vec<(String, toml::Table)> {
    let root = workspace();
    let top: toml::Table = std::fs::read_to_string(root.join("Cargo.toml"))
        .unwrap()
        .parse()
        .unwrap();
    top["workspace"]["members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            let folder = m.as_str().unwrap().to_string();
            let manifest = std::fs::read_to_string(root.join(&folder).join("Cargo.toml"))
                .unwrap()
                .parse()
                .unwrap();
            (folder, manifest)
        })
        .collect()
}

/// Source text without comments, string and character literals (their insides become
/// spaces, so that positions and lines stay where they were).
fn code_only(text: &str) -> String {
    let b: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    let blank = |c: char| if c == '\n' { '\n' } else { ' ' };
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < b.len() && b[i] != '\n' {
                out.push(' ');
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(blank(b[i]));
                    i += 1;
                }
            }
        } else if c == 'r' && (next == Some('"') || (next == Some('#') && !prev_is_ident(&b, i))) {
            // a raw string r"..." or r#"..."#
            let mut j = i + 1;
            let mut hashes = 0;
            while j < b.len() && b[j] == '#' {
                hashes += 1;
                j += 1;
            }
            if j < b.len() && b[j] == '"' && !prev_is_ident(&b, i) {
                let end: String = std::iter::once('"')
                    .chain(std::iter::repeat_n('#', hashes))
                    .collect();
                let rest: String = b[j + 1..].iter().collect();
                let length = rest
                    .find(&end)
                    .map(|p| rest[..p].chars().count())
                    .unwrap_or(rest.chars().count());
                for k in i..(j + 1 + length + end.chars().count()).min(b.len()) {
                    out.push(blank(b[k]));
                }
                i = j + 1 + length + end.chars().count();
            } else {
                out.push(c);
                i += 1;
            }
        } else if c == '"' {
            out.push(' ');
            i += 1;
            while i < b.len() && b[i] != '"' {
                if b[i] == '\\' {
                    out.push(' ');
                    i += 1;
                }
                if i < b.len() {
                    out.push(blank(b[i]));
                    i += 1;
                }
            }
            out.push(' ');
            i += 1;
        } else if c == '\'' {
            // a character literal ('a', '\n', '\u{1F600}'), not a lifetime ('a)
            let close = if next == Some('\\') {
                (i + 2..b.len().min(i + 12)).find(|&k| b[k] == '\'')
            } else if b.get(i + 2) == Some(&'\'') {
                Some(i + 2)
            } else {
                None
            };
            match close {
                Some(k) => {
                    for _ in i..=k {
                        out.push(' ');
                    }
                    i = k + 1;
                }
                None => {
                    out.push(c);
                    i += 1;
                }
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

fn prev_is_ident(b: &[char], i: usize) -> bool {
    i > 0 && (b[i - 1].is_alphanumeric() || b[i - 1] == '_')
}

/// The code with its inline test modules (`#[cfg(test)] mod tests { ... }`) blanked, and
/// `super::` inside other inline modules (`pub mod clock { ... }`) read as the file's
/// own module.
fn without_inline_modules(code: &str) -> String {
    let mut out: Vec<char> = code.chars().collect();
    let mut search = 0;
    loop {
        let text: String = out.iter().collect();
        let Some(found) = text[search..].find("mod ") else {
            break;
        };
        let at = search + found;
        search = at + 4;
        if at > 0 && is_ident_char(text[..at].chars().last().unwrap()) {
            continue;
        }
        let after = &text[at + 4..];
        let name_length = after.chars().take_while(|c| is_ident_char(*c)).count();
        let rest = after[name_length..].trim_start();
        if name_length == 0 || !rest.starts_with('{') {
            continue;
        }
        let open = at + 4 + name_length + (after[name_length..].len() - rest.len());
        // the matching brace
        let chars: Vec<char> = text.chars().collect();
        let (mut depth, mut close) = (0i32, chars.len());
        for (k, c) in chars.iter().enumerate().skip(open) {
            if *c == '{' {
                depth += 1;
            } else if *c == '}' {
                depth -= 1;
                if depth == 0 {
                    close = k;
                    break;
                }
            }
        }
        let line_start = text[..at].rfind('\n').map(|p| p + 1).unwrap_or(0);
        let previous_line = text[..line_start.saturating_sub(1)]
            .rfind('\n')
            .map(|p| &text[p + 1..line_start])
            .unwrap_or(&text[..line_start]);
        let is_test =
            previous_line.contains("cfg(test)") || text[line_start..at].contains("cfg(test)");
        if is_test {
            for c in out.iter_mut().take(close + 1).skip(open) {
                if *c != '\n' {
                    *c = ' ';
                }
            }
        } else {
            let body: String = out[open..close].iter().collect();
            let body = body.replace("super::", "self:: ");
            for (k, c) in body.chars().enumerate() {
                out[open + k] = c;
            }
        }
        search = open + 1;
    }
    out.into_iter().collect()
}

/// One module of a crate: its path from the crate's root and its file.
#[derive(Debug, Clone)]
struct Module {
    path: Vec<String>,
    file: PathBuf,
    /// the file is lib.rs, main.rs or mod.rs: its children lie beside it
    owns_folder: bool,
}

/// The `mod name;` lines of a file (without a body), the test modules left out.
fn declared_modules(code: &str, original: &str) -> Vec<String> {
    let mut names = Vec::new();
    let lines: Vec<&str> = code.lines().collect();
    let originals: Vec<&str> = original.lines().collect();
    for (n, line) in lines.iter().enumerate() {
        let words: Vec<&str> = line
            .split(|c: char| c.is_whitespace() || c == ';')
            .filter(|w| !w.is_empty())
            .collect();
        let Some(at) = words.iter().position(|w| *w == "mod") else {
            continue;
        };
        let before_ok = words[..at].iter().all(|w| {
            w.starts_with("pub")
                || w.starts_with("#[")
                || w.ends_with(']')
                || w.starts_with("(crate)")
        });
        if !before_ok || !line.trim_end().ends_with(';') {
            continue;
        }
        let Some(name) = words.get(at + 1) else {
            continue;
        };
        // a test module: #[cfg(test)] on this line or the line before
        let attributes = format!(
            "{} {}",
            if n > 0 { originals[n - 1] } else { "" },
            originals[n]
        );
        if attributes.contains("cfg(test)") {
            continue;
        }
        names.push(name.to_string());
    }
    names
}

fn child_file(parent: &Module, name: &str) -> Option<(PathBuf, bool)> {
    let folder = if parent.owns_folder {
        parent.file.parent().unwrap().to_path_buf()
    } else {
        parent
            .file
            .parent()
            .unwrap()
            .join(parent.file.file_stem().unwrap())
    };
    let flat = folder.join(format!("{name}.rs"));
    let nested = folder.join(name).join("mod.rs");
    if flat.is_file() {
        Some((flat, false))
    } else if nested.is_file() {
        Some((nested, true))
    } else {
        None
    }
}

/// Every module of a crate whose root file is `root`, found through its `mod` lines.
fn modules_of(root: &Path) -> Vec<Module> {
    let mut found = Vec::new();
    let mut queue = vec![Module {
        path: vec![],
        file: root.to_path_buf(),
        owns_folder: true,
    }];
    while let Some(module) = queue.pop() {
        let original = std::fs::read_to_string(&module.file).unwrap();
        let code = code_only(&original);
        for name in declared_modules(&code, &original) {
            if let Some((file, owns_folder)) = child_file(&module, &name) {
                let mut path = module.path.clone();
                path.push(name);
                queue.push(Module {
                    path,
                    file,
                    owns_folder,
                });
            }
        }
        found.push(module);
    }
    found
}

/// The paths a `use` tree names, each whole: `a::{b, c::{d, self}}` gives a::b, a::c::d,
/// a::c.
fn expand_use(tree: &str) -> Vec<Vec<String>> {
    fn split_top(s: &str) -> Vec<String> {
        let mut parts = Vec::new();
        let mut depth = 0;
        let mut current = String::new();
        for c in s.chars() {
            match c {
                '{' => {
                    depth += 1;
                    current.push(c)
                }
                '}' => {
                    depth -= 1;
                    current.push(c)
                }
                ',' if depth == 0 => parts.push(std::mem::take(&mut current)),
                _ => current.push(c),
            }
        }
        parts.push(current);
        parts
            .into_iter()
            .map(|p| p.trim().to_string())
            .filter(|p| !p.is_empty())
            .collect()
    }
    fn walk(prefix: &[String], tree: &str, out: &mut Vec<Vec<String>>) {
        let tree = tree.trim();
        if let Some(open) = tree.find('{') {
            let head = tree[..open].trim().trim_end_matches("::");
            let inner = &tree[open + 1..tree.rfind('}').unwrap_or(tree.len())];
            let mut base = prefix.to_vec();
            base.extend(
                head.split("::")
                    .filter(|s| !s.trim().is_empty())
                    .map(|s| s.trim().to_string()),
            );
            for part in split_top(inner) {
                walk(&base, &part, out);
            }
        } else {
            let without_rename = tree.split(" as ").next().unwrap().trim();
            let mut path = prefix.to_vec();
            for segment in without_rename.split("::") {
                let segment = segment.trim();
                if segment == "self" && !path.is_empty() {
                    continue;
                }
                if !segment.is_empty() {
                    path.push(segment.to_string());
                }
            }
            out.push(path);
        }
    }
    let mut out = Vec::new();
    walk(&[], tree, &mut out);
    out
}

fn is_ident_char(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The module paths a file names: its `use` trees and the paths in its code that begin
/// with `crate`, `super`, `self` or one of its own child modules.
fn named_paths(code: &str, children: &[String]) -> Vec<Vec<String>> {
    let mut paths = Vec::new();
    let mut rest = String::new();
    // use statements
    let mut i = 0;
    let chars: Vec<char> = code.chars().collect();
    while i < chars.len() {
        let at_word = (i == 0 || !is_ident_char(chars[i - 1]))
            && chars[i..].starts_with(&['u', 's', 'e'])
            && chars.get(i + 3).is_some_and(|c| c.is_whitespace());
        if at_word {
            let end = (i..chars.len())
                .find(|&k| chars[k] == ';')
                .unwrap_or(chars.len());
            let tree: String = chars[i + 3..end].iter().collect();
            let tree = tree.trim().trim_start_matches("::");
            paths.extend(expand_use(tree));
            for _ in i..end {
                rest.push(' ');
            }
            i = end;
        } else {
            rest.push(chars[i]);
            i += 1;
        }
    }
    // paths in the code
    let chars: Vec<char> = rest.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        if is_ident_char(chars[i]) && (i == 0 || !is_ident_char(chars[i - 1])) {
            // `$crate::` in a macro's body names where the macro is expanded, not an
            // import of the file the macro is written in
            let preceded_by_path = (i >= 2 && chars[i - 1] == ':' && chars[i - 2] == ':')
                || (i >= 1 && chars[i - 1] == '$');
            let mut segments = Vec::new();
            let mut j = i;
            loop {
                let start = j;
                while j < chars.len() && is_ident_char(chars[j]) {
                    j += 1;
                }
                segments.push(chars[start..j].iter().collect::<String>());
                if j + 2 < chars.len()
                    && chars[j] == ':'
                    && chars[j + 1] == ':'
                    && is_ident_char(chars[j + 2])
                {
                    j += 2;
                } else {
                    break;
                }
            }
            let first = segments[0].as_str();
            if !preceded_by_path
                && segments.len() > 1
                && (matches!(first, "crate" | "super" | "self")
                    || children.iter().any(|c| c == first))
            {
                paths.push(segments);
            }
            i = j.max(i + 1);
        } else {
            i += 1;
        }
    }
    paths
}

/// The module a path names, from module `here`: the absolute path of its longest prefix
/// that is a module of the crate.
fn resolve(
    here: &[String],
    path: &[String],
    modules: &BTreeMap<Vec<String>, PathBuf>,
) -> Option<Vec<String>> {
    let mut absolute: Vec<String> = Vec::new();
    let mut segments = path.iter().peekable();
    match segments.peek().map(|s| s.as_str()) {
        Some("crate") => {
            segments.next();
        }
        Some("super") => {
            absolute = here.to_vec();
            while segments.peek().map(|s| s.as_str()) == Some("super") {
                segments.next();
                absolute.pop()?;
            }
        }
        Some("self") => {
            segments.next();
            absolute = here.to_vec();
        }
        Some(_) => {
            // relative to this module: one of its children
            absolute = here.to_vec();
            let mut candidate = absolute.clone();
            candidate.push(path[0].clone());
            if !modules.contains_key(&candidate) {
                return None;
            }
        }
        None => return None,
    }
    let mut best = absolute.clone();
    for segment in segments {
        absolute.push(segment.clone());
        if modules.contains_key(&absolute) {
            best = absolute.clone();
        } else {
            break;
        }
    }
    Some(best)
}

/// The file graph of the whole workspace: file -> (file -> names it takes).
fn file_graph() -> BTreeMap<String, BTreeMap<String, BTreeSet<String>>> {
    let root = workspace();
    let mut graph = BTreeMap::new();
    for (folder, _) in members() {
        let source = root.join(&folder).join("src");
        let mut roots: Vec<PathBuf> = ["lib.rs", "main.rs"]
            .iter()
            .map(|f| source.join(f))
            .filter(|p| p.is_file())
            .collect();
        if let Ok(bins) = std::fs::read_dir(source.join("bin")) {
            roots.extend(
                bins.flatten()
                    .map(|e| e.path())
                    .filter(|p| p.extension().is_some_and(|e| e == "rs")),
            );
        }
        for crate_root in roots {
            let modules = modules_of(&crate_root);
            let files: BTreeMap<Vec<String>, PathBuf> = modules
                .iter()
                .map(|m| (m.path.clone(), m.file.clone()))
                .collect();
            let name = |p: &Path| p.strip_prefix(&root).unwrap().display().to_string();
            for module in &modules {
                let original = std::fs::read_to_string(&module.file).unwrap();
                let code = code_only(&original);
                let children = declared_modules(&code, &original);
                let code = without_inline_modules(&code);
                let edges: &mut BTreeMap<String, BTreeSet<String>> =
                    graph.entry(name(&module.file)).or_default();
                for path in named_paths(&code, &children) {
                    let Some(target) = resolve(&module.path, &path, &files) else {
                        continue;
                    };
                    let target_file = &files[&target];
                    if *target_file == module.file {
                        continue;
                    }
                    let item = path.last().unwrap().clone();
                    edges.entry(name(target_file)).or_default().insert(item);
                }
            }
        }
    }
    graph
}

/// The strongly connected parts of more than one file (Tarjan's algorithm).
fn circles(graph: &BTreeMap<String, BTreeMap<String, BTreeSet<String>>>) -> Vec<Vec<String>> {
    struct State<'a> {
        graph: &'a BTreeMap<String, BTreeMap<String, BTreeSet<String>>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on_stack: BTreeSet<&'a str>,
        next: usize,
        found: Vec<Vec<String>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a str) {
        s.index.insert(v, s.next);
        s.low.insert(v, s.next);
        s.next += 1;
        s.stack.push(v);
        s.on_stack.insert(v);
        if let Some(edges) = s.graph.get(v) {
            for w in edges.keys() {
                let w = w.as_str();
                if !s.index.contains_key(w) {
                    visit(s, w);
                    let low = s.low[w].min(s.low[v]);
                    s.low.insert(v, low);
                } else if s.on_stack.contains(w) {
                    let low = s.index[w].min(s.low[v]);
                    s.low.insert(v, low);
                }
            }
        }
        if s.low[v] == s.index[v] {
            let mut part = Vec::new();
            loop {
                let w = s.stack.pop().unwrap();
                s.on_stack.remove(w);
                part.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if part.len() > 1 {
                part.sort();
                s.found.push(part);
            }
        }
    }
    let mut state = State {
        graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        next: 0,
        found: Vec::new(),
    };
    for v in graph.keys() {
        if !state.index.contains_key(v.as_str()) {
            visit(&mut state, v);
        }
    }
    state.found
}

#[test]
fn no_file_imports_a_file_that_imports_it() {
    let graph = file_graph();
    let found = circles(&graph);
    let mut report = String::new();
    for (n, part) in found.iter().enumerate() {
        report += &format!("circle {}: {}\n", n + 1, part.join(", "));
        for a in part {
            for (b, names) in &graph[a] {
                if part.contains(b) {
                    let names: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
                    report += &format!("  {a} -> {b}: {}\n", names.join(", "));
                }
            }
        }
    }
    assert!(found.is_empty(), "files that import each other:\n{report}");
}

#[test]
fn the_reader_finds_a_circle_it_is_shown() {
    // the checker itself, on a made-up graph and on made-up source: a checker that finds
    // nothing would pass the test above whatever the house
    let mut graph: BTreeMap<String, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    for (a, b) in [("a", "b"), ("b", "c"), ("c", "a"), ("c", "d"), ("e", "d")] {
        graph
            .entry(a.into())
            .or_default()
            .entry(b.into())
            .or_default()
            .insert("x".into());
    }
    assert_eq!(
        circles(&graph),
        vec![vec!["a".to_string(), "b".into(), "c".into()]]
    );

    let code = code_only(
        "use super::{types::Value, Slave};\n// crate::not::this\nlet s = \"crate::nor::this\";\nfn f() { crate::archive::unpack(); child::go(); other::x(); }\n",
    );
    let paths = named_paths(&code, &["child".to_string()]);
    let shown: Vec<String> = paths.iter().map(|p| p.join("::")).collect();
    assert_eq!(
        shown,
        [
            "super::types::Value",
            "super::Slave",
            "crate::archive::unpack",
            "child::go"
        ]
    );
    let modules: BTreeMap<Vec<String>, PathBuf> = [
        (vec![], PathBuf::from("lib.rs")),
        (vec!["master".to_string()], PathBuf::from("master/mod.rs")),
        (
            vec!["master".to_string(), "types".to_string()],
            PathBuf::from("master/types.rs"),
        ),
    ]
    .into_iter()
    .collect();
    let here = vec!["master".to_string(), "execution".to_string()];
    assert_eq!(
        resolve(&here, &paths[0], &modules),
        Some(vec!["master".to_string(), "types".to_string()])
    );
    assert_eq!(
        resolve(&here, &paths[1], &modules),
        Some(vec!["master".to_string()])
    );
    assert_eq!(resolve(&here, &paths[2], &modules), Some(vec![]));
    assert_eq!(
        expand_use("crate::a::{self, b::{C, D as E}, f}"),
        vec![
            vec!["crate".to_string(), "a".into()],
            vec!["crate".to_string(), "a".into(), "b".into(), "C".into()],
            vec!["crate".to_string(), "a".into(), "b".into(), "D".into()],
            vec!["crate".to_string(), "a".into(), "f".into()],
        ]
    );
}

/// The workspace crates each crate depends on (`[dependencies]`, the target-specific ones
/// too; path dependencies only): package name -> (folder, dependencies' package names).
fn crate_graph() -> BTreeMap<String, (String, BTreeSet<String>)> {
    let members = members();
    let folder_to_name: BTreeMap<PathBuf, String> = members
        .iter()
        .map(|(folder, manifest)| {
            let name = manifest["package"]["name"].as_str().unwrap().to_string();
            (workspace().join(folder).canonicalize().unwrap(), name)
        })
        .collect();
    let mut graph = BTreeMap::new();
    for (folder, manifest) in &members {
        let name = manifest["package"]["name"].as_str().unwrap().to_string();
        let mut tables: Vec<&toml::Table> = Vec::new();
        if let Some(d) = manifest.get("dependencies").and_then(|d| d.as_table()) {
            tables.push(d);
        }
        if let Some(targets) = manifest.get("target").and_then(|t| t.as_table()) {
            for target in targets.values() {
                if let Some(d) = target.get("dependencies").and_then(|d| d.as_table()) {
                    tables.push(d);
                }
            }
        }
        let mut deps = BTreeSet::new();
        for table in tables {
            for spec in table.values() {
                if let Some(path) = spec.get("path").and_then(|p| p.as_str()) {
                    let target = workspace().join(folder).join(path).canonicalize().unwrap();
                    deps.insert(folder_to_name[&target].clone());
                }
            }
        }
        graph.insert(name, (folder.clone(), deps));
    }
    graph
}

/// The floors of the workspace, from Cargo.toml files: a crate stands one floor above the
/// highest crate it depends on; floor 1 depends on no crate of the workspace. As text, the
/// top floor first, each crate with the crates it stands on.
fn floors_diagram() -> String {
    let graph = crate_graph();
    fn floor(
        name: &str,
        graph: &BTreeMap<String, (String, BTreeSet<String>)>,
        known: &mut BTreeMap<String, usize>,
    ) -> usize {
        if let Some(f) = known.get(name) {
            return *f;
        }
        let f = 1 + graph[name]
            .1
            .iter()
            .map(|d| floor(d, graph, known))
            .max()
            .unwrap_or(0);
        known.insert(name.to_string(), f);
        f
    }
    let mut known = BTreeMap::new();
    for name in graph.keys() {
        floor(name, &graph, &mut known);
    }
    let top = known.values().copied().max().unwrap_or(0);
    let mut text = String::new();
    for level in (1..=top).rev() {
        for (name, (folder, deps)) in &graph {
            if known[name] != level {
                continue;
            }
            let on: Vec<&str> = deps.iter().map(|d| d.as_str()).collect();
            let label = if *name == folder.replace('/', "-") || name == folder {
                name.clone()
            } else {
                format!("{name} ({folder}/)")
            };
            let line = format!(
                "floor {level}  {label:<30}{}",
                if on.is_empty() {
                    String::new()
                } else {
                    format!("on {}", on.join(", "))
                }
            );
            text += line.trim_end();
            text.push('\n');
        }
    }
    text
}

#[test]
fn the_readme_draws_the_floors_as_cargo_keeps_them() {
    let readme = std::fs::read_to_string(workspace().join("README.md")).unwrap();
    let begin = "<!-- floors: drawn from the Cargo.toml files; tests/tests/house.rs checks it -->\n```text\n";
    let start = readme
        .find(begin)
        .expect("README.md has a Layout section with the floors' diagram")
        + begin.len();
    let end = start + readme[start..].find("```").unwrap();
    let drawn = &readme[start..end];
    let expected = floors_diagram();
    assert_eq!(
        drawn, expected,
        "README.md's floors differ from the Cargo.toml files; the diagram as they are:\n{expected}"
    );
}
