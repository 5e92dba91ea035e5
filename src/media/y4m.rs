//! YUV4MPEG2 (`.y4m`) in and out. Written as 4:4:4 (`C444`), BT.601 limited range; read in
//! 4:4:4, 4:2:2 and 4:2:0 (any siting) and mono, 8 bits a sample or 9 to 16 (`C420p10`,
//! brought to 8 bits).

use super::{MediaError, Video};
use image::{Rgb, RgbImage};
use std::path::Path;

/// BT.601 limited-range Y′CbCr of an RGB pixel, in 16-bit fixed point (within 1 of the
/// exact rounding on 0.15% of colours; four times faster than floating point).
#[inline]
fn rgb_to_yuv(p: [u8; 3]) -> [u8; 3] {
    let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
    const HALF: i32 = 1 << 15;
    let y = (16829 * r + 33039 * g + 6416 * b + (16 << 16) + HALF) >> 16;
    let u = (-9714 * r - 19070 * g + 28784 * b + (128 << 16) + HALF) >> 16;
    let v = (28784 * r - 24103 * g - 4681 * b + (128 << 16) + HALF) >> 16;
    [y as u8, u as u8, v as u8]
}

fn yuv_to_rgb(y: u8, u: u8, v: u8) -> [u8; 3] {
    let (y, u, v) = (
        (y as f64 - 16.0) * 255.0 / 219.0,
        (u as f64 - 128.0) * 255.0 / 224.0,
        (v as f64 - 128.0) * 255.0 / 224.0,
    );
    let r = y + 1.402 * v;
    let g = y - 0.344136 * u - 0.714136 * v;
    let b = y + 1.772 * u;
    [
        r.round().clamp(0.0, 255.0) as u8,
        g.round().clamp(0.0, 255.0) as u8,
        b.round().clamp(0.0, 255.0) as u8,
    ]
}

/// Rational frame rate for a Y4M header (`F25:1`, `F30000:1001`, …).
fn fps_ratio(fps: f64) -> (u64, u64) {
    if (fps - fps.round()).abs() < 1e-9 {
        return (fps.round() as u64, 1);
    }
    for den in [1001u64, 1000, 100, 10] {
        let num = fps * den as f64;
        if (num - num.round()).abs() < 1e-6 {
            return (num.round() as u64, den);
        }
    }
    ((fps * 1000.0).round() as u64, 1000)
}

/// The Y4M stream header for `w`×`h` frames at `fps` (4:4:4).
pub(super) fn y4m_header(w: u32, h: u32, fps: f64) -> String {
    let (n, d) = fps_ratio(fps);
    format!("YUV4MPEG2 W{w} H{h} F{n}:{d} Ip A1:1 C444\n")
}

/// One Y4M frame (`FRAME` line and Y, U, V planes) of `frame`, into `out` (cleared first).
pub(super) fn y4m_frame(frame: &RgbImage, out: &mut Vec<u8>) {
    let plane = frame.width() as usize * frame.height() as usize;
    out.clear();
    out.extend_from_slice(b"FRAME\n");
    out.resize(6 + plane * 3, 0);
    let (y, uv) = out[6..].split_at_mut(plane);
    let (u, v) = uv.split_at_mut(plane);
    for (i, p) in frame.pixels().enumerate() {
        let [py, pu, pv] = rgb_to_yuv(p.0);
        y[i] = py;
        u[i] = pu;
        v[i] = pv;
    }
}

/// A Y4M stream written frame by frame to any writer (a pipe, standard output), flushed after
/// each frame so a reader sees it at once. Every frame must have the first frame's size.
pub struct Y4mStream<W: std::io::Write> {
    out: W,
    fps: f64,
    size: Option<(u32, u32)>,
    buf: Vec<u8>,
}

impl<W: std::io::Write> Y4mStream<W> {
    /// A stream at `fps` frames per second; the header goes out with the first frame.
    pub fn new(out: W, fps: f64) -> Self {
        Y4mStream {
            out,
            fps,
            size: None,
            buf: Vec::new(),
        }
    }

    /// Writes one frame (and, before the first, the header), then flushes.
    pub fn push(&mut self, frame: &RgbImage) -> std::io::Result<()> {
        let dims = frame.dimensions();
        match self.size {
            None => {
                self.out
                    .write_all(y4m_header(dims.0, dims.1, self.fps).as_bytes())?;
                self.size = Some(dims);
            }
            Some(size) if size != dims => {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    format!(
                        "frame of {}x{} in a {}x{} Y4M stream",
                        dims.0, dims.1, size.0, size.1
                    ),
                ));
            }
            Some(_) => {}
        }
        y4m_frame(frame, &mut self.buf);
        self.out.write_all(&self.buf)?;
        self.out.flush()
    }
}

/// The Y4M bytes of `frames` at `fps`.
pub fn y4m_bytes(frames: &[RgbImage], fps: f64) -> Vec<u8> {
    let (w, h) = frames.first().map_or((0, 0), |f| f.dimensions());
    let mut out = y4m_header(w, h, fps).into_bytes();
    let mut buf = Vec::new();
    for f in frames {
        y4m_frame(f, &mut buf);
        out.extend_from_slice(&buf);
    }
    out
}

/// Writes a `.y4m` (whatever `path`'s extension) atomically, frame by frame. All frames must
/// have one size.
pub fn write_y4m(path: &Path, frames: &[RgbImage], fps: f64) -> Result<(), MediaError> {
    super::VideoWriter::with_kind(path, super::VideoKind::Y4m, fps, None)?
        .write_all(frames)
        .map(|_| ())
}

/// The chroma layout (`444`, `422`, `420` or `mono`) and the bits a sample of a Y4M colour
/// space such as `420jpeg`, `420p10`, `444` or `mono16`; `None` for one this reader does not
/// know (`444alpha`, more than 16 bits).
fn colour_space(cs: &str) -> Option<(&'static str, u32)> {
    let (sub, rest) = ["444", "422", "420", "mono"]
        .into_iter()
        .find_map(|p| cs.strip_prefix(p).map(|r| (p, r)))?;
    let depth = match rest {
        "" | "jpeg" | "paldv" | "mpeg2" => 8,
        r => r.strip_prefix('p').unwrap_or(r).parse().ok()?,
    };
    (8..=16).contains(&depth).then_some((sub, depth))
}

/// Reads a `.y4m` file.
pub fn read_y4m(path: &Path) -> Result<Video, MediaError> {
    let bytes = std::fs::read(path).map_err(|e| MediaError::io(path, e))?;
    parse_y4m(&bytes, &path.display().to_string())
}

/// Parses Y4M bytes; `source` names them in errors.
pub fn parse_y4m(bytes: &[u8], source: &str) -> Result<Video, MediaError> {
    let err = |m: String| MediaError::Format {
        path: source.to_string(),
        message: m,
    };
    let nl = bytes
        .iter()
        .position(|&b| b == b'\n')
        .ok_or_else(|| err("no Y4M header line".into()))?;
    let header = std::str::from_utf8(&bytes[..nl]).map_err(|_| err("header is not text".into()))?;
    let mut tokens = header.split(' ');
    if tokens.next() != Some("YUV4MPEG2") {
        return Err(err("not a YUV4MPEG2 file (bad signature)".into()));
    }
    let (mut w, mut h, mut fps, mut cs) = (0usize, 0usize, 25.0, "420jpeg".to_string());
    for t in tokens {
        // The key is the first character, which need not be one byte (found by fuzzing).
        let (k, v) = t.split_at(t.chars().next().map_or(0, char::len_utf8));
        match k {
            "W" => w = v.parse().map_err(|_| err(format!("bad width {v:?}")))?,
            "H" => h = v.parse().map_err(|_| err(format!("bad height {v:?}")))?,
            "F" => {
                let (a, b) = v
                    .split_once(':')
                    .ok_or_else(|| err(format!("bad frame rate {v:?}")))?;
                let (a, b): (f64, f64) = (
                    a.parse()
                        .map_err(|_| err(format!("bad frame rate {v:?}")))?,
                    b.parse()
                        .map_err(|_| err(format!("bad frame rate {v:?}")))?,
                );
                if a <= 0.0 || b <= 0.0 {
                    return Err(err(format!("bad frame rate {v:?}")));
                }
                fps = a / b;
            }
            "C" => cs = v.to_string(),
            _ => {}
        }
    }
    let side = super::MAX_FRAME_SIDE as usize;
    if w == 0 || h == 0 || w > side || h > side {
        return Err(err(format!(
            "frame size {w}×{h} (expected 1..={side} each)"
        )));
    }
    let (sub, depth) = colour_space(&cs).ok_or_else(|| {
        err(format!(
            "colour space C{cs} not supported (expected 444, 422, 420 or mono, 8 to 16 bits, as in C420jpeg or C420p10)"
        ))
    })?;
    let (cw, ch, mono) = match sub {
        "444" => (w, h, false),
        "422" => (w.div_ceil(2), h, false),
        "420" => (w.div_ceil(2), h.div_ceil(2), false),
        _ => (0, 0, true),
    };
    // Samples above 8 bits are 16-bit little-endian words, brought to 8 bits by rounding.
    let bytes_per_sample = if depth > 8 { 2 } else { 1 };
    let sample = |p: &[u8], i: usize| -> u8 {
        if bytes_per_sample == 1 {
            p[i]
        } else {
            let v = u16::from_le_bytes([p[2 * i], p[2 * i + 1]]) as u32;
            ((v + (1 << (depth - 9))) >> (depth - 8)).min(255) as u8
        }
    };
    let (luma_len, chroma_len) = (w * h * bytes_per_sample, cw * ch * bytes_per_sample);
    let frame_len = luma_len + 2 * chroma_len;
    let mut at = nl + 1;
    let mut frames = Vec::new();
    while at < bytes.len() {
        let end = bytes[at..]
            .iter()
            .position(|&b| b == b'\n')
            .map(|p| at + p)
            .ok_or_else(|| err(format!("frame {} header not terminated", frames.len())))?;
        if !bytes[at..end].starts_with(b"FRAME") {
            return Err(err(format!(
                "frame {}: expected FRAME at byte {at}",
                frames.len()
            )));
        }
        at = end + 1;
        // Each frame is checked against the bytes left before its image is allocated.
        if bytes.len() - at < frame_len {
            return Err(err(format!(
                "frame {} truncated: {} of {frame_len} bytes (the header says {w}×{h} C{cs}; the file has {} bytes)",
                frames.len(),
                bytes.len() - at,
                bytes.len()
            )));
        }
        let d = &bytes[at..at + frame_len];
        let (yp, up, vp) = (
            &d[..luma_len],
            &d[luma_len..luma_len + chroma_len],
            &d[luma_len + chroma_len..],
        );
        let img = RgbImage::from_fn(w as u32, h as u32, |x, y| {
            let (x, y) = (x as usize, y as usize);
            let yy = sample(yp, y * w + x);
            if mono {
                return Rgb(yuv_to_rgb(yy, 128, 128));
            }
            let (cx, cy) = (x * cw / w, y * ch / h);
            let c = cy * cw + cx;
            Rgb(yuv_to_rgb(yy, sample(up, c), sample(vp, c)))
        });
        frames.push(img);
        at += frame_len;
    }
    Ok(Video { frames, fps })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn y4m_round_trip_is_close_and_keeps_rate() {
        let frames: Vec<RgbImage> = (0..3)
            .map(|k| {
                RgbImage::from_fn(8, 6, |x, y| {
                    Rgb([(x * 30) as u8, (y * 40) as u8, (k * 60) as u8])
                })
            })
            .collect();
        let v = parse_y4m(&y4m_bytes(&frames, 25.0), "t.y4m").unwrap();
        assert_eq!(v.frames.len(), 3);
        assert_eq!(v.fps, 25.0);
        for (a, b) in frames.iter().zip(&v.frames) {
            for (p, q) in a.pixels().zip(b.pixels()) {
                for k in 0..3 {
                    assert!((p.0[k] as i32 - q.0[k] as i32).abs() <= 2, "{p:?} {q:?}");
                }
            }
        }
    }

    #[test]
    fn truncated_y4m_names_the_frame() {
        let frames = vec![RgbImage::new(4, 4); 2];
        let b = y4m_bytes(&frames, 25.0);
        let e = parse_y4m(&b[..b.len() - 5], "t.y4m")
            .unwrap_err()
            .to_string();
        assert!(e.contains("frame 1 truncated"), "{e}");
        assert!(parse_y4m(b"RIFF....", "x").is_err());
    }

    #[test]
    fn ten_bit_420_is_read_as_ten_bit() {
        // 4x2 frames of 10-bit 4:2:0, limited range: white (Y 940) on the left half, black
        // (Y 64) on the right, neutral chroma (512); samples are 16-bit little-endian.
        let (w, h) = (4usize, 2usize);
        let mut b =
            format!("YUV4MPEG2 W{w} H{h} F25:1 Ip A1:1 C420p10 XYSCSS=420P10\n").into_bytes();
        for _ in 0..2 {
            b.extend_from_slice(b"FRAME\n");
            for _y in 0..h {
                for x in 0..w {
                    let v: u16 = if x < 2 { 940 } else { 64 };
                    b.extend_from_slice(&v.to_le_bytes());
                }
            }
            for _ in 0..2 * (w / 2) * (h / 2) {
                b.extend_from_slice(&512u16.to_le_bytes());
            }
        }
        let v = parse_y4m(&b, "ten.y4m").unwrap();
        assert_eq!(v.frames.len(), 2);
        assert_eq!(v.frames[1].get_pixel(0, 1).0, [255, 255, 255]);
        assert_eq!(v.frames[1].get_pixel(3, 0).0, [0, 0, 0]);
        // A layout this reader does not know is refused, not misread.
        let alpha = b"YUV4MPEG2 W2 H2 F25:1 C444alpha\nFRAME\n".to_vec();
        assert!(parse_y4m(&alpha, "a.y4m").is_err());
    }

    #[test]
    fn a_header_token_starting_with_a_multibyte_character_is_an_error() {
        let e = parse_y4m(
            "YUV4MPEG2 W8 H6 \u{716}x F25:1\nFRAME\n".as_bytes(),
            "m.y4m",
        );
        assert!(e.is_err());
    }

    #[test]
    fn fractional_rates_are_exact_ratios() {
        assert_eq!(fps_ratio(29.97002997002997), (30000, 1001));
        assert_eq!(fps_ratio(25.0), (25, 1));
    }
}
