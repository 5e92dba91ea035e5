//! Text as people write it (issue #19): the share of the hand-written sentences of
//! `tests/data/text/sentences.tsv` whose words the front end reads exactly as expected.
//!
//! Only `Frontend::builtin().phones(text)` and the words' `text` are used, so the same file
//! measures any version of the front end.

use mouthpiece::phonetics::Frontend;
use std::path::Path;

/// Words compared as a reader would: lower case, a hyphen as a space, white space collapsed.
fn canonical(s: &str) -> String {
    s.to_lowercase()
        .replace('-', " ")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

/// The sentences: (line, text, expected words, whether it is in the part written after the
/// rules were fixed — the line `# written after the rules above were fixed` and below).
fn sentences() -> Vec<(usize, String, String, bool)> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/text/sentences.tsv");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut out = Vec::new();
    let mut held_out = false;
    for (i, line) in text.lines().enumerate() {
        if line.starts_with("# written after the rules") {
            held_out = true;
        }
        if line.trim().is_empty() || line.starts_with('#') {
            continue;
        }
        let (t, expected) = line
            .split_once('\t')
            .unwrap_or_else(|| panic!("{}:{}: expected TEXT<TAB>WORDS", path.display(), i + 1));
        out.push((i + 1, t.to_string(), canonical(expected), held_out));
    }
    out
}

#[test]
fn real_world_sentences_are_read_as_people_say_them() {
    let fe = Frontend::builtin();
    let set = sentences();
    assert!(set.len() >= 100, "{} sentences", set.len());
    let mut right = 0;
    let (mut held, mut held_right) = (0, 0);
    for (line, text, expected, held_out) in &set {
        held += *held_out as usize;
        let got = match fe.phones(text) {
            Ok(u) => canonical(
                &u.words
                    .iter()
                    .map(|w| w.text.as_str())
                    .collect::<Vec<_>>()
                    .join(" "),
            ),
            Err(e) => format!("error: {e}"),
        };
        if &got == expected {
            right += 1;
            held_right += *held_out as usize;
        } else {
            println!("line {line}: {text}\n    expected: {expected}\n    got:      {got}");
        }
    }
    let share = right as f64 / set.len() as f64;
    println!(
        "read right: {right} of {} sentences ({:.1}%); of the {held} written after the rules were fixed: {held_right} ({:.1}%)",
        set.len(),
        100.0 * share,
        100.0 * held_right as f64 / held.max(1) as f64
    );
    assert!(share >= 0.9, "only {:.1}% read right", 100.0 * share);
}
