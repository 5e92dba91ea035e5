//! Every measured figure of the README and of `docs/figures.md` names the command that
//! produces it (issue #16, item 12), and the commands the two name exist: a
//! `cargo test --test NAME [FILTER]` has its test file (and a test whose name holds FILTER), a
//! `cargo bench --bench NAME` its bench, and a `mouthpiece SUBCOMMAND` answers `--help`.
//!
//! A *block* is a section under a heading; in the README, a bold lead-in paragraph
//! (`**Codec** (…)`) also starts one, up to the next one or the next heading (the figures page
//! puts its command at the head of each section and comments below it in bold lead-ins). A
//! table belongs to the block it sits in. A block that states a
//! measurement (a number with a unit: dB, ms, px, %, MB, bit/s, ×, s) must hold a command in
//! backticks or in a fenced code block.

use std::collections::BTreeSet;
use std::path::Path;

fn read(rel: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)).unwrap()
}

/// Splits lines into blocks at headings (and at bold lead-ins when `at_bold`); each block is
/// (first line, text outside code, the commands: inline code spans and fenced code lines).
fn blocks(lines: &[&str], at_bold: bool) -> Vec<(String, String, Vec<String>)> {
    let mut out: Vec<(String, String, Vec<String>)> = Vec::new();
    let mut fenced = false;
    for line in lines {
        if line.starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            if let Some(b) = out.last_mut() {
                b.2.push(line.trim().to_string());
            }
            continue;
        }
        if (at_bold && line.starts_with("**")) || line.starts_with('#') || out.is_empty() {
            out.push((line.to_string(), String::new(), Vec::new()));
        }
        let b = out.last_mut().unwrap();
        b.1.push_str(line);
        b.1.push('\n');
    }
    for b in &mut out {
        // Inline code may wrap over lines; join them first.
        let joined = b.1.replace('\n', " ");
        let mut spans = Vec::new();
        let mut rest = joined.as_str();
        let mut prose = String::new();
        while let Some(i) = rest.find('`') {
            prose.push_str(&rest[..i]);
            let after = &rest[i + 1..];
            let Some(j) = after.find('`') else { break };
            spans.push(after[..j].trim().to_string());
            rest = &after[j + 1..];
        }
        prose.push_str(rest);
        b.1 = prose;
        b.2.extend(spans);
    }
    out
}

/// Whether `text` states a measurement: a digit, then (after digits, `,`, `.`, spaces) a unit.
fn has_measurement(text: &str) -> bool {
    const UNITS: &[&str] = &[
        "dB", "ms", "px", "%", "MB", "GB", "bit/s", "kbit/s", "×", "s ", "s,", "s;", "s)", "s.",
    ];
    let chars: Vec<(usize, char)> = text.char_indices().collect();
    for (k, &(_, c)) in chars.iter().enumerate() {
        if !c.is_ascii_digit() || (k > 0 && chars[k - 1].1.is_alphanumeric()) {
            continue;
        }
        let mut m = k;
        while m < chars.len() && (chars[m].1.is_ascii_digit() || ",. ".contains(chars[m].1)) {
            m += 1;
        }
        if m < chars.len() {
            let tail = &text[chars[m].0..];
            if UNITS.iter().any(|u| tail.starts_with(u)) {
                return true;
            }
        }
    }
    false
}

fn is_command(c: &str) -> bool {
    ["cargo ", "mouthpiece ", "eval ", "hyperfine "]
        .iter()
        .any(|p| c.starts_with(p))
}

/// The blocks of `lines` that state a measurement without naming a command.
fn uncredited(lines: &[&str], at_bold: bool) -> Vec<String> {
    blocks(lines, at_bold)
        .into_iter()
        .filter(|(_, prose, cmds)| has_measurement(prose) && !cmds.iter().any(|c| is_command(c)))
        .map(|(first, _, _)| first)
        .collect()
}

#[test]
fn the_measurement_finder_sees_units_and_not_names() {
    assert!(has_measurement("mean 16.3 ms, median"));
    assert!(has_measurement("| paper1 | 3,350 | 3.34 | 53.92 dB |"));
    assert!(has_measurement("508× real time"));
    assert!(has_measurement("85% within 25 ms"));
    assert!(!has_measurement("MP4 through ffmpeg, mode 1"));
    assert!(!has_measurement("Rhubarb 1.14's shapes"));
    let credited = ["**X** (`cargo test --test model`): 32.0 dB"];
    assert!(uncredited(&credited, true).is_empty());
    let bare = [
        "**X**: 32.0 dB at t = 1",
        "",
        "**Y** (`mouthpiece eval codec`): 3 ms",
    ];
    assert_eq!(
        uncredited(&bare, true),
        vec!["**X**: 32.0 dB at t = 1".to_string()]
    );
    assert!(uncredited(&bare, false).is_empty());
}

#[test]
fn every_measured_figure_names_its_command() {
    let readme = read("README.md");
    let figures = read("docs/figures.md");
    let mut bad = Vec::new();
    for (doc, text, at_bold) in [
        ("README.md", &readme, true),
        ("docs/figures.md", &figures, false),
    ] {
        for b in uncredited(&text.lines().collect::<Vec<_>>(), at_bold) {
            bad.push(format!("{doc}: {b}"));
        }
    }
    assert!(
        bad.is_empty(),
        "figures without a command in their block:\n{}",
        bad.join("\n")
    );
}

#[test]
fn the_commands_named_beside_figures_exist() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = read("README.md");
    let figures = read("docs/figures.md");
    let mut cmds: BTreeSet<String> = BTreeSet::new();
    for (text, at_bold) in [(&readme, true), (&figures, false)] {
        for (_, _, c) in blocks(&text.lines().collect::<Vec<_>>(), at_bold) {
            cmds.extend(c.into_iter().filter(|c| is_command(c)));
        }
    }
    let mut subcommands: BTreeSet<Vec<String>> = BTreeSet::new();
    let mut problems = Vec::new();
    let mut cargo_seen = 0;
    for c in &cmds {
        let words: Vec<&str> = c.split_whitespace().collect();
        match words.as_slice() {
            ["cargo", "test", "--test", name, rest @ ..] => {
                cargo_seen += 1;
                let file = root.join("tests").join(format!("{name}.rs"));
                match std::fs::read_to_string(&file) {
                    Err(_) => problems.push(format!("`{c}`: no tests/{name}.rs")),
                    Ok(src) => {
                        if let Some(filter) = rest.first().filter(|f| !f.starts_with('-')) {
                            if !src.contains(&format!("fn {filter}")) {
                                problems.push(format!(
                                    "`{c}`: no test in tests/{name}.rs starts with {filter}"
                                ));
                            }
                        }
                    }
                }
            }
            // `cargo bench --bench NAME` is a placeholder.
            ["cargo", "bench", "--bench", name, ..] if *name != name.to_uppercase() => {
                cargo_seen += 1;
                if !root.join("benches").join(format!("{name}.rs")).exists() {
                    problems.push(format!("`{c}`: no benches/{name}.rs"));
                }
            }
            ["mouthpiece", rest @ ..] | ["eval", rest @ ..]
                if !rest.is_empty() && !rest[0].starts_with('-') =>
            {
                let mut sub: Vec<String> = Vec::new();
                if words[0] == "eval" {
                    sub.push("eval".into());
                }
                sub.push(rest[0].to_string());
                if sub[0] == "eval" && sub.len() == 1 {
                    if let Some(w) = rest.get(1).filter(|w| !w.starts_with('-')) {
                        sub.push(w.to_string());
                    }
                }
                subcommands.insert(sub);
            }
            _ => {}
        }
    }
    assert!(cargo_seen >= 10, "only {cargo_seen} cargo commands found");
    assert!(subcommands.len() >= 5, "{subcommands:?}");
    for sub in &subcommands {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_mouthpiece"))
            .args(sub)
            .arg("--help")
            .output()
            .unwrap();
        if !o.status.success() {
            problems.push(format!("`mouthpiece {} --help` fails", sub.join(" ")));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
