//! The bytes of a label file to text: UTF-8 or UTF-16 as the tools that write them do.

use super::error::LabelError;

/// Decodes label file bytes: UTF-8 (with or without BOM) or UTF-16 LE/BE (BOM, or guessed
/// from zero bytes as Praat writes it).
pub fn decode_text(bytes: &[u8], path: &str) -> Result<String, LabelError> {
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
        [0xFF, 0xFE, rest @ ..] => utf16(true, rest),
        [0xFE, 0xFF, rest @ ..] => utf16(false, rest),
        [0xEF, 0xBB, 0xBF, rest @ ..] => utf8(rest, path),
        [a, 0, ..] if *a != 0 => utf16(true, bytes),
        [0, b, ..] if *b != 0 => utf16(false, bytes),
        _ => utf8(bytes, path),
    }
}

fn utf8(bytes: &[u8], path: &str) -> Result<String, LabelError> {
    String::from_utf8(bytes.to_vec()).map_err(|e| {
        let line = 1 + bytes[..e.utf8_error().valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        LabelError::Encoding {
            path: format!("{path}:{line}"),
            message: "not valid UTF-8 (nor UTF-16 with a byte-order mark)".into(),
        }
    })
}
