//! Where every command's text comes from: `--text "…"`, `--text-file FILE`, or `-` (standard
//! input) in place of either. One helper, so every command reads text the same way.

use anyhow::{bail, Context, Result};
use std::io::Read;
use std::path::Path;

/// The text of a `--text`-style value: itself, or standard input when it is `-`.
pub fn text_arg(value: &str) -> Result<String> {
    if value == "-" {
        return read_stdin();
    }
    Ok(value.to_string())
}

/// The text of a file (`-`: standard input), UTF-8 with an optional byte-order mark, or UTF-16
/// (as Windows Notepad saves "Unicode" text) or UTF-32 with one; an error names the file and
/// the byte where it stops being UTF-8.
pub fn text_file(path: &Path) -> Result<String> {
    if path == Path::new("-") {
        return read_stdin();
    }
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    decode(bytes, &path.display().to_string())
}

/// The text from either source (`--text` wins when both are given; clap refuses both).
pub fn text_from(text: Option<&str>, file: Option<&Path>) -> Result<Option<String>> {
    match (text, file) {
        (Some(t), _) => text_arg(t).map(Some),
        (None, Some(p)) => text_file(p).map(Some),
        (None, None) => Ok(None),
    }
}

/// Like [`text_from`], but one of the two is needed and the text must have something in it.
pub fn required_text(text: Option<&str>, file: Option<&Path>) -> Result<String> {
    let Some(t) = text_from(text, file)? else {
        bail!("give the text: TEXT, --text-file FILE, or - to read it from standard input");
    };
    if t.trim().is_empty() {
        bail!(
            "{}: no text to say (it is empty)",
            source_name(text, file, "the text")
        );
    }
    Ok(t)
}

/// Where [`text_from`]'s text comes from, for messages: standard input, the file, or
/// `inline` for text given on the command line.
pub fn source_name(text: Option<&str>, file: Option<&Path>, inline: &str) -> String {
    match (text, file) {
        (Some("-"), _) => "standard input".into(),
        (None, Some(p)) if p == Path::new("-") => "standard input".into(),
        (None, Some(p)) => p.display().to_string(),
        _ => inline.into(),
    }
}

fn read_stdin() -> Result<String> {
    let mut bytes = Vec::new();
    std::io::stdin()
        .read_to_end(&mut bytes)
        .context("reading the text from standard input")?;
    decode(bytes, "standard input")
}

fn decode(bytes: Vec<u8>, name: &str) -> Result<String> {
    // UTF-16 and UTF-32 with their marks, and UTF-16 without one (NUL bytes, which text
    // does not hold, beside letters), as the label reader decodes them.
    if bytes.starts_with(&[0xFF, 0xFE])
        || bytes.starts_with(&[0xFE, 0xFF])
        || bytes.starts_with(&[0, 0, 0xFE, 0xFF])
        || bytes.contains(&0)
    {
        let text = mouthpiece::phonetics::labels::text::decode_text(&bytes, name)?;
        if let Some(at) = text.find('\0') {
            let line = text[..at].matches('\n').count() + 1;
            bail!(
                "{name}: line {line} holds a NUL character: not text, or UTF-32 without a \
                 byte-order mark (save it as UTF-8)"
            );
        }
        // (decode_text has taken off any byte-order mark.)
        return Ok(text);
    }
    match String::from_utf8(bytes) {
        Ok(s) => Ok(s.strip_prefix('\u{feff}').map(str::to_string).unwrap_or(s)),
        Err(e) => {
            let (line, at) = mouthpiece::phonetics::labels::text::utf8_error_at(&e);
            bail!("{name}: not UTF-8 text (line {line}, byte {at})")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_that_is_not_utf8_is_named_with_its_line_and_byte() {
        let e = decode(b"ok\nbad \xff here".to_vec(), "t.txt")
            .unwrap_err()
            .to_string();
        assert_eq!(e, "t.txt: not UTF-8 text (line 2, byte 7)");
        assert_eq!(decode("\u{feff}hi".as_bytes().to_vec(), "b").unwrap(), "hi");
    }

    #[test]
    fn utf16_without_a_byte_order_mark_is_read_and_nul_bytes_refused() {
        let text = "Bobby ripped the ledger.\r\nTwice.";
        let le: Vec<u8> = text.encode_utf16().flat_map(u16::to_le_bytes).collect();
        let be: Vec<u8> = text.encode_utf16().flat_map(u16::to_be_bytes).collect();
        assert_eq!(decode(le, "le.txt").unwrap(), text);
        assert_eq!(decode(be, "be.txt").unwrap(), text);
        // UTF-32 without a mark reads as UTF-16 with NULs between the letters: refused.
        let utf32: Vec<u8> = text
            .chars()
            .flat_map(|c| (c as u32).to_le_bytes())
            .collect();
        let e = decode(utf32, "t32.txt").unwrap_err().to_string();
        assert!(
            e.starts_with("t32.txt: line 1 holds a NUL character"),
            "{e}"
        );
        let e = decode(b"ok\nbad\0".to_vec(), "nul.txt")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("nul.txt: line 2 holds a NUL"), "{e}");
    }

    #[test]
    fn utf16_with_a_byte_order_mark_is_read_and_a_broken_one_named() {
        let text = "Bobby ripped the ledger — twice";
        let le: Vec<u8> = [0xFF, 0xFE]
            .into_iter()
            .chain(text.encode_utf16().flat_map(u16::to_le_bytes))
            .collect();
        let be: Vec<u8> = [0xFE, 0xFF]
            .into_iter()
            .chain(text.encode_utf16().flat_map(u16::to_be_bytes))
            .collect();
        assert_eq!(decode(le.clone(), "le.txt").unwrap(), text);
        assert_eq!(decode(be, "be.txt").unwrap(), text);
        let e = decode(le[..le.len() - 1].to_vec(), "odd.txt")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("odd.txt") && e.contains("odd number of bytes"),
            "{e}"
        );
        // UTF-32's mark begins as UTF-16 LE's: read as UTF-32, not as UTF-16 with NULs.
        let utf32: Vec<u8> = [0xFF, 0xFE, 0, 0]
            .into_iter()
            .chain(text.chars().flat_map(|c| (c as u32).to_le_bytes()))
            .collect();
        assert_eq!(decode(utf32.clone(), "d32.txt").unwrap(), text);
        let utf32be: Vec<u8> = [0, 0, 0xFE, 0xFF]
            .into_iter()
            .chain(text.chars().flat_map(|c| (c as u32).to_be_bytes()))
            .collect();
        assert_eq!(decode(utf32be, "d32be.txt").unwrap(), text);
        let mut bad = utf32;
        bad[8..12].copy_from_slice(&0xD800u32.to_le_bytes());
        let e = decode(bad, "bad32.txt").unwrap_err().to_string();
        assert!(
            e.contains("bad32.txt") && e.contains("0xd800 at byte 8"),
            "{e}"
        );
    }
}
