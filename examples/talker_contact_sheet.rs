//! Draws the talker's contact sheet: frames from the middle of the bilabials, labiodentals,
//! dentals/alveolars and open vowels of the paper's test sentence (sentence 0), each with a
//! copy below it showing the 68 landmarks and a 2× close-up of the mouth.
//! `cargo run --example talker_contact_sheet -- [OUT.png]` (default
//! `docs/images/talker-contact-sheet.png`).

use image::{Rgb, RgbImage};
use mouthpiece::corpus::synth::{BuiltinCorpus, TalkerConfig};
use mouthpiece::corpus::CorpusSource;
use mouthpiece::Phone;
use plotters::prelude::*;
use plotters::style::FontStyle;

const CELL_W: u32 = 180;
const CELL_H: u32 = 190;
const LABEL_H: u32 = 20;
const COLS: u32 = 8;
const ZOOM_H: u32 = 90;
/// Height of one frame's block: frame, landmark copy, mouth close-up.
const BLOCK_H: u32 = 2 * (CELL_H + LABEL_H) + ZOOM_H + LABEL_H;

fn main() -> anyhow::Result<()> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "docs/images/talker-contact-sheet.png".into());
    plotters::style::register_font(
        "sans-serif",
        FontStyle::Normal,
        include_bytes!("../assets/fonts/DejaVuSans.ttf"),
    )
    .map_err(|_| anyhow::anyhow!("the embedded font does not parse"))?;
    let corpus = BuiltinCorpus::new(TalkerConfig::with_sentences(1));
    let al = corpus.load_alignment(0)?.expect("alignment");
    let fps = corpus.info().frame_rate;
    use Phone::*;
    let wanted = |p: Phone| {
        matches!(
            p,
            B | P | M | F | V | Dh | Th | T | D | N | L | Aa | Ae | Ao | Aw | Ay | Uw | Iy
        )
    };
    let mut picks: Vec<(usize, Phone)> = Vec::new();
    for s in &al.segments {
        if wanted(s.phone) {
            let k = (s.mid_s() * fps).round() as usize;
            if picks.last().is_none_or(|&(j, _)| j + 1 < k) {
                picks.push((k, s.phone));
            }
        }
    }
    picks.truncate(16);
    let rows = (picks.len() as u32).div_ceil(COLS);
    let (w, h) = (COLS * CELL_W, rows * BLOCK_H);
    let mut sheet = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    let mut labels = Vec::new();
    for (n, &(k, phone)) in picks.iter().enumerate() {
        let (img, shape) = corpus.load_frame(0, k)?;
        let (x0, y0) = (90i64, 45i64);
        let col = n as u32 % COLS;
        let row = n as u32 / COLS;
        for copy in 0..2u32 {
            let oy = row * BLOCK_H + copy * (CELL_H + LABEL_H) + LABEL_H;
            let ox = col * CELL_W;
            let mut cell = RgbImage::new(CELL_W, CELL_H);
            for (x, y, p) in cell.enumerate_pixels_mut() {
                let (sx, sy) = (x as i64 + x0, y as i64 + y0);
                if sx >= 0 && sy >= 0 && (sx as u32) < img.width() && (sy as u32) < img.height() {
                    *p = *img.get_pixel(sx as u32, sy as u32);
                }
            }
            if copy == 1 {
                for (i, pt) in shape.points.iter().enumerate() {
                    let (cx, cy) = (pt.x - x0 as f64, pt.y - y0 as f64);
                    let colour = if i >= 48 {
                        Rgb([40, 255, 80])
                    } else {
                        Rgb([255, 240, 40])
                    };
                    for dy in -1i64..=1 {
                        for dx in -1i64..=1 {
                            let (px, py) = (cx.round() as i64 + dx, cy.round() as i64 + dy);
                            if dx * dy == 0
                                && px >= 0
                                && py >= 0
                                && px < CELL_W as i64
                                && py < CELL_H as i64
                            {
                                cell.put_pixel(px as u32, py as u32, colour);
                            }
                        }
                    }
                }
            }
            image::imageops::overlay(&mut sheet, &cell, ox as i64, oy as i64);
            if copy == 0 {
                labels.push((ox, oy - LABEL_H, format!("frame {k}  /{}/", phone)));
            }
        }
        // Mouth close-up, 2× nearest neighbour, centred between landmarks 62 and 66.
        let (mx, my) = (
            0.5 * (shape.points[62].x + shape.points[66].x),
            0.5 * (shape.points[62].y + shape.points[66].y),
        );
        let zoom = RgbImage::from_fn(CELL_W, ZOOM_H, |x, y| {
            let sx = (mx + (x as f64 - CELL_W as f64 / 2.0) / 2.0).floor() as i64;
            let sy = (my + (y as f64 - ZOOM_H as f64 / 2.0) / 2.0).floor() as i64;
            if sx >= 0 && sy >= 0 && (sx as u32) < img.width() && (sy as u32) < img.height() {
                *img.get_pixel(sx as u32, sy as u32)
            } else {
                Rgb([255, 255, 255])
            }
        });
        let oy = row * BLOCK_H + 2 * (CELL_H + LABEL_H) + LABEL_H;
        image::imageops::overlay(&mut sheet, &zoom, (col * CELL_W) as i64, oy as i64);
    }
    {
        let mut buf = sheet.into_raw();
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            let font = ("sans-serif", 14).into_font().color(&BLACK);
            for (x, y, t) in &labels {
                root.draw_text(t, &font, (*x as i32 + 6, *y as i32 + 3))?;
            }
            root.present()?;
        }
        sheet = RgbImage::from_raw(w, h, buf).expect("buffer size");
    }
    if let Some(dir) = std::path::Path::new(&out).parent() {
        std::fs::create_dir_all(dir)?;
    }
    sheet.save(&out)?;
    println!(
        "{out}: {} frames of {:?}",
        picks.len(),
        corpus.sentences()[0].text
    );
    Ok(())
}
