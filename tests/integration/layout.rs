//! The crate's layout: no two files of `src/` import each other, directly
//! or through others (an import circle), so that each module can be read
//! after the ones it names and changed without its readers turning round.
//!
//! The graph is built at file level from the crate's own paths, read from
//! `src/` as it is (nothing is compiled or written):
//!
//! - the files are the library's modules, found from `lib.rs` through its
//!   `mod x;` declarations (`x.rs` or `x/mod.rs`); `#[cfg(test)]` items and
//!   the test files they declare are left out;
//! - an edge goes from a file to the file of each module it names in a
//!   `use` (`crate::…`, `super::…`, `self::…`, or a child module's name) or
//!   in a `crate::…`, `super::…` or `self::…` path in its code; an item's
//!   path names the file of its longest module prefix (`crate::server::Responses`
//!   is `server/mod.rs`, where it is re-exported);
//! - a `pub use child::X` in a parent is an edge parent → child; a `mod x;`
//!   declaration is none (a parent declaring its child imports nothing).

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::path::{Path, PathBuf};

/// A token of Rust source, as much as this test needs.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Token {
    /// An identifier or keyword (raw identifiers without their `r#`).
    Ident(String),
    /// `::`.
    Path,
    /// Any other character that is not white space.
    Punct(char),
}

/// The tokens of `text`, without comments, strings or character literals
/// (a literal becomes one `Punct('"')`).
fn tokens(text: &str) -> Vec<Token> {
    let c: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < c.len() {
        let ch = c[i];
        let next = c.get(i + 1).copied();
        if ch.is_whitespace() {
            i += 1;
        } else if ch == '/' && next == Some('/') {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if ch == '/' && next == Some('*') {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
        } else if let Some(end) = raw_string_end(&c, i) {
            out.push(Token::Punct('"'));
            i = end;
        } else if ch == '"' || (ch == 'b' && next == Some('"')) {
            i += if ch == 'b' { 2 } else { 1 };
            while i < c.len() && c[i] != '"' {
                i += if c[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
            out.push(Token::Punct('"'));
        } else if ch == '\'' || (ch == 'b' && next == Some('\'')) {
            let start = if ch == 'b' { i + 1 } else { i };
            if c.get(start + 1) == Some(&'\\') {
                // An escaped character literal.
                i = start + 2;
                while i < c.len() && c[i] != '\'' {
                    i += 1;
                }
                i += 1;
                out.push(Token::Punct('"'));
            } else if c.get(start + 2) == Some(&'\'') {
                i = start + 3;
                out.push(Token::Punct('"'));
            } else {
                // A lifetime or a label: its name is no path.
                i = start + 1;
                while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                    i += 1;
                }
            }
        } else if ch.is_alphabetic() || ch == '_' {
            let start = if ch == 'r' && next == Some('#') {
                i + 2
            } else {
                i
            };
            i = start;
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
            out.push(Token::Ident(c[start..i].iter().collect()));
        } else if ch.is_ascii_digit() {
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_' || c[i] == '.') {
                if c[i] == '.' && !c.get(i + 1).is_some_and(|d| d.is_ascii_digit()) {
                    break;
                }
                i += 1;
            }
        } else if ch == ':' && next == Some(':') {
            out.push(Token::Path);
            i += 2;
        } else {
            out.push(Token::Punct(ch));
            i += 1;
        }
    }
    out
}

/// Where the raw string literal starting at `i` (`r"`, `r#"`, `br#"`…) ends.
fn raw_string_end(c: &[char], i: usize) -> Option<usize> {
    if i > 0 && (c[i - 1].is_alphanumeric() || c[i - 1] == '_') {
        return None;
    }
    let mut j = i;
    if c.get(j) == Some(&'b') {
        j += 1;
    }
    if c.get(j) != Some(&'r') {
        return None;
    }
    j += 1;
    let mut hashes = 0;
    while c.get(j) == Some(&'#') {
        hashes += 1;
        j += 1;
    }
    if c.get(j) != Some(&'"') {
        return None;
    }
    j += 1;
    while j < c.len() {
        if c[j] == '"' && (1..=hashes).all(|k| c.get(j + k) == Some(&'#')) {
            return Some(j + 1 + hashes);
        }
        j += 1;
    }
    Some(c.len())
}

fn ident(t: Option<&Token>) -> Option<&str> {
    match t {
        Some(Token::Ident(s)) => Some(s),
        _ => None,
    }
}

/// The index after the item starting at `i`: up to its `;`, or through the
/// block that closes it.
fn skip_item(t: &[Token], mut i: usize) -> usize {
    let mut depth = 0usize;
    while i < t.len() {
        match t[i] {
            Token::Punct('(') | Token::Punct('[') => depth += 1,
            Token::Punct(')') | Token::Punct(']') => depth = depth.saturating_sub(1),
            Token::Punct(';') if depth == 0 => return i + 1,
            Token::Punct('{') if depth == 0 => return skip_block(t, i),
            _ => {}
        }
        i += 1;
    }
    i
}

/// The index after the `{ … }` block opening at `i`.
fn skip_block(t: &[Token], mut i: usize) -> usize {
    let mut depth = 0usize;
    while i < t.len() {
        match t[i] {
            Token::Punct('{') => depth += 1,
            Token::Punct('}') => {
                depth -= 1;
                if depth == 0 {
                    return i + 1;
                }
            }
            _ => {}
        }
        i += 1;
    }
    i
}

/// The index after the attribute `#[ … ]` at `i`, and whether it is `#[cfg(test)]`.
fn attribute(t: &[Token], i: usize) -> (usize, bool) {
    let mut j = i + 2;
    let mut depth = 1;
    while j < t.len() && depth > 0 {
        match t[j] {
            Token::Punct('[') => depth += 1,
            Token::Punct(']') => depth -= 1,
            _ => {}
        }
        j += 1;
    }
    let test = t[i + 2..j.saturating_sub(1)]
        == [
            Token::Ident("cfg".into()),
            Token::Punct('('),
            Token::Ident("test".into()),
            Token::Punct(')'),
        ];
    (j, test)
}

/// The paths a `use` tree names, each as its segments (a glob's without
/// the `*`, `self` in a group as the group's prefix).
fn use_paths(t: &[Token], mut i: usize) -> (Vec<Vec<String>>, usize) {
    fn tree(t: &[Token], i: &mut usize, prefix: &[String], out: &mut Vec<Vec<String>>) {
        let mut path = prefix.to_vec();
        loop {
            match t.get(*i) {
                Some(Token::Ident(s)) if s == "self" && !path.is_empty() => {
                    *i += 1;
                }
                Some(Token::Ident(s)) if s == "as" => {
                    *i += 2;
                    break;
                }
                Some(Token::Ident(s)) => {
                    path.push(s.clone());
                    *i += 1;
                }
                Some(Token::Path) => *i += 1,
                Some(Token::Punct('*')) => {
                    *i += 1;
                    break;
                }
                Some(Token::Punct('{')) => {
                    *i += 1;
                    while !matches!(t.get(*i), Some(Token::Punct('}')) | None) {
                        tree(t, i, &path, out);
                        if t.get(*i) == Some(&Token::Punct(',')) {
                            *i += 1;
                        }
                    }
                    *i += 1;
                    return;
                }
                _ => break,
            }
        }
        out.push(path);
    }
    let mut out = Vec::new();
    tree(t, &mut i, &[], &mut out);
    while i < t.len() && t[i] != Token::Punct(';') {
        i += 1;
    }
    (out, i + 1)
}

/// One module of the library: its path from the crate root and its file.
#[derive(Debug)]
struct Module {
    path: Vec<String>,
    file: PathBuf,
}

/// What one file says: the modules it declares (inline ones with their
/// place) and the paths it names, each with the module it is named in.
#[derive(Default)]
struct FileFacts {
    /// `mod x;` declarations (not `#[cfg(test)]`), by the module they are in.
    declared: Vec<(Vec<String>, String)>,
    /// Inline `mod x { … }` (not `#[cfg(test)]`): modules of this same file.
    inline: Vec<Vec<String>>,
    /// (the module the path is in, the path, whether it came from a `use`).
    paths: Vec<(Vec<String>, Vec<String>, bool)>,
}

fn facts(text: &str, module: &[String]) -> FileFacts {
    let t = tokens(text);
    let mut f = FileFacts::default();
    // The inline modules open around the current token: (path, the depth of
    // braces at which the module's block closes).
    let mut stack: Vec<(Vec<String>, usize)> = vec![(module.to_vec(), 0)];
    let mut depth = 0usize;
    let mut i = 0;
    while i < t.len() {
        let here = stack.last().unwrap().0.clone();
        match &t[i] {
            Token::Punct('#') if t.get(i + 1) == Some(&Token::Punct('[')) => {
                let (after, test) = attribute(&t, i);
                i = after;
                if test {
                    // Further attributes of the same item, then the item.
                    while t.get(i) == Some(&Token::Punct('#')) {
                        i = attribute(&t, i).0;
                    }
                    i = skip_item(&t, i);
                }
                continue;
            }
            Token::Punct('#')
                if t.get(i + 1) == Some(&Token::Punct('!'))
                    && t.get(i + 2) == Some(&Token::Punct('[')) =>
            {
                i = attribute(&t, i + 1).0;
                continue;
            }
            Token::Punct('{') => depth += 1,
            Token::Punct('}') => {
                depth -= 1;
                if stack.len() > 1 && stack.last().unwrap().1 == depth {
                    stack.pop();
                }
            }
            Token::Ident(k) if k == "mod" => {
                if let Some(name) = ident(t.get(i + 1)) {
                    match t.get(i + 2) {
                        Some(Token::Punct(';')) => {
                            f.declared.push((here.clone(), name.to_string()));
                            i += 3;
                            continue;
                        }
                        Some(Token::Punct('{')) => {
                            let mut inner = here.clone();
                            inner.push(name.to_string());
                            f.inline.push(inner.clone());
                            stack.push((inner, depth));
                            depth += 1;
                            i += 3;
                            continue;
                        }
                        _ => {}
                    }
                }
            }
            Token::Ident(k) if k == "use" && t.get(i + 1) != Some(&Token::Punct('<')) => {
                let (paths, after) = use_paths(&t, i + 1);
                for p in paths {
                    f.paths.push((here.clone(), p, true));
                }
                i = after;
                continue;
            }
            Token::Ident(k)
                if (k == "crate" || k == "super" || k == "self")
                    && t.get(i + 1) == Some(&Token::Path)
                    && t.get(i.wrapping_sub(1)) != Some(&Token::Path) =>
            {
                let mut p = vec![k.clone()];
                let mut j = i + 1;
                while t.get(j) == Some(&Token::Path) {
                    match ident(t.get(j + 1)) {
                        Some(s) => p.push(s.to_string()),
                        None => break,
                    }
                    j += 2;
                }
                f.paths.push((here.clone(), p, false));
                i = j;
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    f
}

/// The library's modules (files and inline modules) and every file's facts.
fn modules(src: &Path) -> (Vec<Module>, BTreeMap<PathBuf, FileFacts>) {
    let mut mods = Vec::new();
    let mut all = BTreeMap::new();
    // (file, the module it is, the directory its children's files are in)
    let mut todo = VecDeque::from([(src.join("lib.rs"), Vec::<String>::new(), src.to_path_buf())]);
    while let Some((file, path, dir)) = todo.pop_front() {
        let text =
            std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let f = facts(&text, &path);
        mods.push(Module {
            path: path.clone(),
            file: file.clone(),
        });
        for inner in &f.inline {
            mods.push(Module {
                path: inner.clone(),
                file: file.clone(),
            });
        }
        for (parent, name) in &f.declared {
            let mut d = dir.clone();
            for seg in &parent[path.len()..] {
                d.push(seg);
            }
            let flat = d.join(format!("{name}.rs"));
            let folder = d.join(name).join("mod.rs");
            let (child, child_dir) = if flat.is_file() {
                (flat, d.join(name))
            } else if folder.is_file() {
                (folder, d.join(name))
            } else {
                panic!("{}: no file for `mod {name};`", file.display());
            };
            let mut p = parent.clone();
            p.push(name.clone());
            todo.push_back((child, p, child_dir));
        }
        all.insert(file, f);
    }
    (mods, all)
}

/// The file-level import graph of the library under `src`, by file names
/// relative to `src`.
fn graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let (mods, all) = modules(src);
    let by_path: BTreeMap<&[String], &Path> = mods
        .iter()
        .map(|m| (m.path.as_slice(), m.file.as_path()))
        .collect();
    let name = |p: &Path| {
        p.strip_prefix(src)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/")
    };
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (file, f) in &all {
        let from = name(file);
        let edges = g.entry(from.clone()).or_default();
        for (here, p, from_use) in &f.paths {
            // The module the path starts from, and the rest of it.
            let mut abs = here.clone();
            let mut rest = &p[..];
            if rest[0] == "crate" {
                abs.clear();
                rest = &rest[1..];
            } else if rest[0] == "self" {
                rest = &rest[1..];
            } else if rest[0] == "super" {
                while rest.first().is_some_and(|s| s == "super") {
                    abs.pop();
                    rest = &rest[1..];
                }
            } else {
                // A `use` of a child module by its name (`pub use web::serve`);
                // anything else (`std::…`, a dependency) is none of ours.
                let mut child = here.clone();
                child.push(rest[0].clone());
                if !*from_use || !by_path.contains_key(child.as_slice()) {
                    continue;
                }
            }
            abs.extend(rest.iter().cloned());
            let target = (0..=abs.len())
                .rev()
                .find_map(|n| by_path.get(&abs[..n]))
                .expect("the crate root is a module");
            let to = name(target);
            if to != from {
                edges.insert(to);
            }
        }
    }
    g
}

/// The strongly connected parts of `g` with more than one file (Tarjan).
fn circles(g: &BTreeMap<String, BTreeSet<String>>) -> Vec<BTreeSet<String>> {
    struct Walk<'a> {
        g: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on_stack: BTreeSet<&'a str>,
        out: Vec<BTreeSet<String>>,
    }
    fn visit<'a>(w: &mut Walk<'a>, v: &'a str) {
        let n = w.index.len();
        w.index.insert(v, n);
        w.low.insert(v, n);
        w.stack.push(v);
        w.on_stack.insert(v);
        for u in w.g.get(v).into_iter().flatten() {
            let u = u.as_str();
            if !w.index.contains_key(u) {
                visit(w, u);
                let l = w.low[v].min(w.low[u]);
                w.low.insert(v, l);
            } else if w.on_stack.contains(u) {
                let l = w.low[v].min(w.index[u]);
                w.low.insert(v, l);
            }
        }
        if w.low[v] == w.index[v] {
            let mut part = BTreeSet::new();
            loop {
                let u = w.stack.pop().unwrap();
                w.on_stack.remove(u);
                part.insert(u.to_string());
                if u == v {
                    break;
                }
            }
            if part.len() > 1 {
                w.out.push(part);
            }
        }
    }
    let mut w = Walk {
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in g.keys() {
        if !w.index.contains_key(v.as_str()) {
            visit(&mut w, v);
        }
    }
    w.out
}

/// The shortest circle through each file of `part`, each once, as
/// `a.rs → b.rs → a.rs`.
fn cycles_in(g: &BTreeMap<String, BTreeSet<String>>, part: &BTreeSet<String>) -> Vec<String> {
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    for start in part {
        // Breadth first from `start` back to it, inside the part.
        let mut came_from: BTreeMap<&str, &str> = BTreeMap::new();
        let mut queue = VecDeque::from([start.as_str()]);
        let mut last = None;
        'search: while let Some(v) = queue.pop_front() {
            for u in &g[v] {
                if !part.contains(u) {
                    continue;
                }
                if u == start {
                    last = Some(v);
                    break 'search;
                }
                if !came_from.contains_key(u.as_str()) {
                    came_from.insert(u, v);
                    queue.push_back(u);
                }
            }
        }
        let mut v = last.expect("a file of a circle is on one");
        let mut cycle = vec![v];
        while v != start.as_str() {
            v = came_from[v];
            cycle.push(v);
        }
        cycle.reverse();
        // The same circle found from another of its files is not repeated.
        let mut key: Vec<&str> = cycle.clone();
        let lowest = (0..key.len()).min_by_key(|&k| key[k]).unwrap();
        key.rotate_left(lowest);
        if seen.insert(key) {
            cycle.push(start);
            out.push(cycle.join(" → "));
        }
    }
    out
}

#[test]
fn no_file_imports_itself_through_others() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let g = graph(&src);
    assert!(
        g.len() > 50 && g.contains_key("live/web.rs"),
        "the library's files were found: {:?}",
        g.keys().collect::<Vec<_>>()
    );
    let parts = circles(&g);
    let report: Vec<String> = parts
        .iter()
        .map(|part| {
            format!(
                "files {}:\n    {}",
                part.iter().cloned().collect::<Vec<_>>().join(", "),
                cycles_in(&g, part).join("\n    ")
            )
        })
        .collect();
    assert!(
        report.is_empty(),
        "import circles in src/ (by the crate's own paths):\n  {}",
        report.join("\n  ")
    );
}

#[test]
fn the_configuration_and_the_http_listeners_know_no_page() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let g = graph(&src);
    let page = |f: &str| f.starts_with("live/") || f.starts_with("annotate/") || f == "metrics.rs";
    let config = |f: &str| f == "config.rs" || f.starts_with("config/");
    let mut wrong = Vec::new();
    for (from, to) in g.iter().flat_map(|(f, ts)| ts.iter().map(move |t| (f, t))) {
        let http = from.starts_with("http/");
        if (config(from) || http) && page(to) || http && config(to) {
            wrong.push(format!("{from} → {to}"));
        }
    }
    assert!(
        g.contains_key("http/guard.rs") && wrong.is_empty(),
        "below the pages, imports of a page (or of the configuration, from http/): {wrong:?}"
    );
}

#[test]
fn the_graph_reads_uses_groups_and_inline_paths() {
    let text = "
        use crate::a::{self, b::{C, D as E}, f::*};
        use super::g::H;
        pub use child::X;
        use std::io;
        #[cfg(test)]
        mod tests { use crate::t::U; }
        mod inner { use super::i::J; }
        fn k() { let s = \"crate::s::T\"; crate::l::m(); /* crate::n::O */ }
    ";
    let f = facts(text, &["p".to_string(), "q".to_string()]);
    let mut paths: Vec<String> = f.paths.iter().map(|(_, p, _)| p.join("::")).collect();
    paths.sort();
    assert_eq!(
        paths,
        [
            "child::X",
            "crate::a",
            "crate::a::b::C",
            "crate::a::b::D",
            "crate::a::f",
            "crate::l::m",
            "std::io",
            "super::g::H",
            "super::i::J",
        ]
    );
    let inner = f.paths.iter().find(|(_, p, _)| p[1] == "i").unwrap();
    assert_eq!(inner.0, ["p", "q", "inner"]);
    let mut g = BTreeMap::new();
    for (from, to) in [("a", "b"), ("b", "c"), ("c", "a"), ("c", "d")] {
        g.entry(from.to_string())
            .or_insert_with(BTreeSet::new)
            .insert(to.to_string());
        g.entry(to.to_string()).or_default();
    }
    let parts = circles(&g);
    assert_eq!(parts.len(), 1);
    assert_eq!(cycles_in(&g, &parts[0]), ["a → b → c → a"]);
}

/// `lib.rs` opens with the crate's Layout: a reader finds every top-level
/// module there, linked by name, before reading any of them.
#[test]
fn the_layout_names_every_module() {
    let lib = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs"))
        .expect("src/lib.rs");
    let layout: String = lib
        .lines()
        .take_while(|l| l.starts_with("//!") || l.trim().is_empty())
        .collect::<Vec<_>>()
        .join("\n");
    let missing: Vec<&str> = lib
        .lines()
        .filter_map(|l| l.strip_prefix("pub mod ")?.strip_suffix(';'))
        .filter(|m| !layout.contains(&format!("[`{m}`]")))
        .collect();
    assert!(
        missing.is_empty(),
        "lib.rs's Layout does not name these modules: {missing:?}"
    );
}
