//! The bytes of a label file to text: UTF-8, UTF-16 or UTF-32 as the tools that write them do.

use super::error::LabelError;

/// Decodes label file bytes: UTF-8 (with or without BOM), UTF-16 LE/BE (BOM, or guessed
/// from zero bytes as Praat writes it) or UTF-32 LE/BE (BOM).
pub fn decode_text(bytes: &[u8], path: &str) -> Result<String, LabelError> {
    let utf32 = |le: bool, body: &[u8]| -> Result<String, LabelError> {
        if !body.len().is_multiple_of(4) {
            return Err(LabelError::Encoding {
                path: path.into(),
                message: "UTF-32 text whose length is not a multiple of 4 bytes".into(),
            });
        }
        body.chunks_exact(4)
            .enumerate()
            .map(|(k, c)| {
                let c = [c[0], c[1], c[2], c[3]];
                let u = if le {
                    u32::from_le_bytes(c)
                } else {
                    u32::from_be_bytes(c)
                };
                char::from_u32(u).ok_or_else(|| LabelError::Encoding {
                    path: path.into(),
                    message: format!(
                        "invalid UTF-32: {u:#x} at byte {} is not a character",
                        4 + 4 * k
                    ),
                })
            })
            .collect()
    };
    let utf16 = |le: bool, body: &[u8]| -> Result<String, LabelError> {
        if !body.len().is_multiple_of(2) {
            return Err(LabelError::Encoding {
                path: path.into(),
                message: "UTF-16 text with an odd number of bytes".into(),
            });
        }
        let units: Vec<u16> = body
            .chunks_exact(2)
            .map(|c| {
                if le {
                    u16::from_le_bytes([c[0], c[1]])
                } else {
                    u16::from_be_bytes([c[0], c[1]])
                }
            })
            .collect();
        String::from_utf16(&units).map_err(|e| LabelError::Encoding {
            path: path.into(),
            message: format!("invalid UTF-16: {e}"),
        })
    };
    match bytes {
        // UTF-32's marks before UTF-16's, which LE's begins with.
        [0xFF, 0xFE, 0, 0, rest @ ..] => utf32(true, rest),
        [0, 0, 0xFE, 0xFF, rest @ ..] => utf32(false, rest),
        [0xFF, 0xFE, rest @ ..] => utf16(true, rest),
        [0xFE, 0xFF, rest @ ..] => utf16(false, rest),
        [0xEF, 0xBB, 0xBF, rest @ ..] => utf8(rest, path),
        [a, 0, ..] if *a != 0 => utf16(true, bytes),
        [0, b, ..] if *b != 0 => utf16(false, bytes),
        _ => utf8(bytes, path),
    }
}

/// Where UTF-8 decoding failed: the line (counted from 1) and the byte offset of the first
/// byte that is not UTF-8.
pub fn utf8_error_at(e: &std::string::FromUtf8Error) -> (usize, usize) {
    let byte = e.utf8_error().valid_up_to();
    let line = 1 + e.as_bytes()[..byte].iter().filter(|&&b| b == b'\n').count();
    (line, byte)
}

fn utf8(bytes: &[u8], path: &str) -> Result<String, LabelError> {
    String::from_utf8(bytes.to_vec()).map_err(|e| {
        let (line, _) = utf8_error_at(&e);
        LabelError::Encoding {
            path: format!("{path}:{line}"),
            message: "not valid UTF-8 (nor UTF-16 with a byte-order mark)".into(),
        }
    })
}
