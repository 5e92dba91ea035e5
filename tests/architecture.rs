//! The stages depend on each other in one direction only: a stage may use the stages below it
//! (and those beside it on its layer, but not both ways), never one above. The layers are
//! those of `docs/architecture.md`; this test reads every `crate::…` and `super::…` path in
//! `src/<stage>/` and `src/<leaf>.rs` and fails naming the file and the path that points up.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Low to high. A stage may refer to its own layer and below. `speech` is listed before it
/// exists so the order already holds when it lands; a missing folder is fine.
const LAYERS: &[&[&str]] = &[
    &["output", "container"],
    &["geometry", "media"],
    &["model", "render"],
    &["phonetics"],
    &["speech"],
    &["corpus"],
    &["animate", "fit"],
    &["codec"],
    &["eval"],
    &["cli"],
];

/// Files of `src/` that are not a stage: the library root (which re-exports the stages) and
/// the binary's entry point.
const ROOTS: &[&str] = &["lib.rs", "main.rs"];

fn layer_of(stage: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&stage))
}

fn is_ident_char(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The text without comments (line comments and block comments; doc comments are comments).
/// String literals are kept: a path inside one is rare and harmless to count.
fn strip_comments(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    let mut in_str = false;
    while let Some(c) = chars.next() {
        if in_str {
            out.push(c);
            if c == '\\' {
                if let Some(d) = chars.next() {
                    out.push(d);
                }
            } else if c == '"' {
                in_str = false;
            }
            continue;
        }
        match (c, chars.peek()) {
            ('"', _) => {
                in_str = true;
                out.push(c);
            }
            ('/', Some('/')) => {
                for d in chars.by_ref() {
                    if d == '\n' {
                        out.push('\n');
                        break;
                    }
                }
            }
            ('/', Some('*')) => {
                chars.next();
                let mut depth = 1;
                let mut prev = ' ';
                for d in chars.by_ref() {
                    match (prev, d) {
                        ('/', '*') => {
                            depth += 1;
                            prev = ' ';
                            continue;
                        }
                        ('*', '/') => {
                            depth -= 1;
                            if depth == 0 {
                                break;
                            }
                            prev = ' ';
                            continue;
                        }
                        (_, '\n') => out.push('\n'),
                        _ => {}
                    }
                    prev = d;
                }
            }
            _ => out.push(c),
        }
    }
    out
}

/// The identifier at the start of `s` (after white space).
fn ident(s: &str) -> &str {
    let s = s.trim_start();
    let end = s.find(|c| !is_ident_char(c)).unwrap_or(s.len());
    &s[..end]
}

/// The first segment of each top-level item of the group that starts `s` (`{a::b, c}` → a, c).
fn group_heads(s: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut depth = 0;
    let mut item_start = true;
    for (i, c) in s.char_indices() {
        match c {
            '{' => {
                depth += 1;
                if depth == 1 {
                    item_start = true;
                    continue;
                }
            }
            '}' => {
                depth -= 1;
                if depth == 0 {
                    break;
                }
            }
            ',' if depth == 1 => {
                item_start = true;
                continue;
            }
            _ => {}
        }
        if depth == 1 && item_start && !c.is_whitespace() {
            item_start = false;
            let head = ident(&s[i..]);
            if !head.is_empty() {
                out.push(head.to_string());
            }
        }
    }
    out
}

/// The crate-level modules a file refers to: every `crate::X` (and `crate::{X, …}`; in the
/// binary, `mouthpiece::X`), and every
/// `super::` chain that climbs out of the file's stage to the crate root. `module` is the
/// file's module path (`["eval", "perceptual", "plan"]`).
fn references(text: &str, module: &[String]) -> BTreeSet<String> {
    let text = strip_comments(text);
    let mut out = BTreeSet::new();
    let mut heads = |rest: &str| {
        if rest.trim_start().starts_with('{') {
            out.extend(group_heads(rest));
        } else {
            let h = ident(rest);
            if !h.is_empty() {
                out.insert(h.to_string());
            }
        }
    };
    // `mouthpiece::` is how the binary (`cli/`) names the library's crate.
    for root in ["crate::", "mouthpiece::"] {
        for (i, _) in text.match_indices(root) {
            if text[..i].ends_with(|c: char| is_ident_char(c) || c == '$' || c == ':') {
                continue;
            }
            heads(&text[i + root.len()..]);
        }
    }
    let mut at = 0;
    while let Some(k) = text[at..].find("super::") {
        let i = at + k;
        at = i + 1;
        if text[..i].ends_with(|c: char| is_ident_char(c) || c == ':') {
            continue; // inside a longer path, counted from its start
        }
        let mut rest = &text[i..];
        let mut ups = 0;
        while let Some(r) = rest.strip_prefix("super::") {
            ups += 1;
            rest = r;
        }
        if ups >= module.len() {
            heads(rest);
        }
    }
    out
}

/// Every stage file: (stage, file, module path).
fn stage_files(src: &Path) -> Vec<(String, PathBuf, Vec<String>)> {
    fn walk(dir: &Path, module: &mut Vec<String>, out: &mut Vec<(PathBuf, Vec<String>)>) {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        entries.sort();
        for p in entries {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            if p.is_dir() {
                module.push(name);
                walk(&p, module, out);
                module.pop();
            } else if let Some(stem) = name.strip_suffix(".rs") {
                let mut m = module.clone();
                if stem != "mod" {
                    m.push(stem.to_string());
                }
                out.push((p.clone(), m));
            }
        }
    }
    let mut out = Vec::new();
    let mut entries: Vec<PathBuf> = std::fs::read_dir(src)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if p.is_dir() {
            let mut files = Vec::new();
            walk(&p, &mut vec![name.clone()], &mut files);
            out.extend(files.into_iter().map(|(f, m)| (name.clone(), f, m)));
        } else if let Some(stem) = name.strip_suffix(".rs") {
            if !ROOTS.contains(&name.as_str()) {
                out.push((stem.to_string(), p.clone(), vec![stem.to_string()]));
            }
        }
    }
    out
}

/// stage → (stage it refers to → first file that does).
fn edges(src: &Path) -> BTreeMap<String, BTreeMap<String, PathBuf>> {
    let mut out: BTreeMap<String, BTreeMap<String, PathBuf>> = BTreeMap::new();
    for (stage, file, module) in stage_files(src) {
        let text = std::fs::read_to_string(&file).unwrap();
        let e = out.entry(stage.clone()).or_default();
        for r in references(&text, &module) {
            if r != stage && layer_of(&r).is_some() {
                e.entry(r).or_insert_with(|| file.clone());
            }
        }
    }
    out
}

fn src_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

#[test]
fn every_stage_sits_on_a_layer() {
    let unplaced: BTreeSet<String> = stage_files(&src_dir())
        .into_iter()
        .map(|(stage, _, _)| stage)
        .filter(|s| layer_of(s).is_none())
        .collect();
    assert!(
        unplaced.is_empty(),
        "src/ has stages on no layer of tests/architecture.rs (and docs/architecture.md): {unplaced:?}"
    );
}

#[test]
fn no_stage_refers_to_a_higher_one() {
    let mut wrong = Vec::new();
    let graph = edges(&src_dir());
    for (from, tos) in &graph {
        let lf = layer_of(from).unwrap();
        for (to, file) in tos {
            let lt = layer_of(to).unwrap();
            let rel = file.strip_prefix(src_dir()).unwrap_or(file).display();
            if lt > lf {
                wrong.push(format!(
                    "src/{rel}: {from} (layer {lf}) refers to {to} (layer {lt}, above it)"
                ));
            } else if lt == lf && graph.get(to).is_some_and(|back| back.contains_key(from)) {
                wrong.push(format!(
                    "src/{rel}: {from} refers to {to} and {to} to {from} (a cycle on layer {lf})"
                ));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "dependencies pointing up:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn references_are_read_from_paths_groups_and_super_chains() {
    let text = "use crate::{geometry::Shape, model::{a, b}};\n\
                // use crate::eval::x;\n\
                /* crate::codec */ let x = crate::corpus::open(\"s\");\n\
                use super::super::fit::Fitter;\n\
                use super::Local;\n\
                let m = mouthpiece::media::read_video(p);\n";
    let m = |p: &[&str]| p.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let r = references(text, &m(&["animate", "phone_models"]));
    assert_eq!(
        r.into_iter().collect::<Vec<_>>(),
        ["corpus", "fit", "geometry", "media", "model"]
    );
    let r = references("use super::Error;", &m(&["eval"]));
    assert_eq!(r.into_iter().collect::<Vec<_>>(), ["Error"]);
}

/// `cargo test --test architecture -- --ignored --nocapture` prints the stage graph drawn in
/// `docs/architecture.md`.
#[test]
#[ignore]
fn print_the_stage_graph() {
    for (from, tos) in edges(&src_dir()) {
        let tos: Vec<&str> = tos.keys().map(String::as_str).collect();
        println!("{from:>10} -> {}", tos.join(", "));
    }
}

/// Inside `phonetics/labels/`, low to high: each file may use only the files of lower rows
/// (through `super::X`); the formats never use each other or the dispatch in `mod.rs`.
const LABEL_FILES: &[&[&str]] = &[
    &["error"],
    &["text", "mapping"],
    &["segments"],
    &["words"],
    &["htk", "textgrid", "csv", "json"],
];

#[test]
fn label_formats_use_only_the_files_below_them() {
    let dir = src_dir().join("phonetics/labels");
    let row = |name: &str| LABEL_FILES.iter().position(|r| r.contains(&name));
    let mut wrong = Vec::new();
    for names in LABEL_FILES {
        for name in *names {
            let text = std::fs::read_to_string(dir.join(format!("{name}.rs"))).unwrap();
            // Paths one `super::` up name siblings or items of mod.rs; the unit tests at the
            // end of a file (`mod tests`) are left out.
            let text = strip_comments(&text);
            let text = text.split("#[cfg(test)]").next().unwrap_or_default();
            let mut used = BTreeSet::new();
            for (i, _) in text.match_indices("super::") {
                if text[..i].ends_with(|c: char| is_ident_char(c) || c == ':') {
                    continue;
                }
                let rest = &text[i + "super::".len()..];
                if rest.starts_with("super::") {
                    continue;
                }
                if rest.trim_start().starts_with('{') {
                    used.extend(group_heads(rest));
                } else {
                    used.insert(ident(rest).to_string());
                }
            }
            for u in used {
                match row(&u) {
                    Some(r) if r < row(name).unwrap() => {}
                    _ => wrong.push(format!("phonetics/labels/{name}.rs uses super::{u}")),
                }
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}
