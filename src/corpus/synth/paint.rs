//! Painting a face geometry: background, skin with Lambertian shading of an ellipsoid head
//! under a drifting light, hair, eyes, brows, nose, lips with a highlight, the dark mouth
//! cavity, teeth and tongue clipped to it, then sensor noise.

use super::face::FaceGeometry;
use super::raster::{coverage, stroke, Canvas, P};
use image::RgbImage;

/// The frame's lighting: a light direction drifting left/right and an overall gain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Lighting {
    /// Horizontal light direction component in [-0.6, 0.6].
    pub light_x: f64,
    /// Overall brightness factor (≈ 1).
    pub gain: f64,
    /// Sensor noise amplitude in grey levels (0 = none).
    pub noise: f32,
    /// Seed of this frame's sensor noise.
    pub noise_seed: u64,
}

const SKIN: [f32; 3] = [226.0, 176.0, 146.0];
const LIP: [f32; 3] = [178.0, 82.0, 86.0];
const HAIR: [f32; 3] = [62.0, 42.0, 30.0];

fn scale(c: [f32; 3], k: f64) -> [f32; 3] {
    [c[0] * k as f32, c[1] * k as f32, c[2] * k as f32]
}

/// Renders a frame.
pub(crate) fn paint(g: &FaceGeometry, width: usize, height: usize, light: &Lighting) -> RgbImage {
    let gain = light.gain;
    let h = height as f64;
    let mut cv = Canvas::new(width, height, |y| {
        let t = y / h;
        scale([120.0, 138.0, 160.0], gain * (1.05 - 0.25 * t))
    });
    let (hcx, hcy) = g.head_centre;
    let (rx, ry) = g.head_radii;
    let (lx, lz) = (light.light_x, 0.85);
    let ly = -0.35;
    let ln = (lx * lx + ly * ly + lz * lz).sqrt();
    let (lx, ly, lz) = (lx / ln, ly / ln, lz / ln);
    let shade = move |x: f64, y: f64| {
        let nx = ((x - hcx) / rx).clamp(-0.99, 0.99);
        let ny = ((y - hcy) / ry).clamp(-0.99, 0.99);
        let nz = (1.0 - nx * nx - ny * ny).max(0.02).sqrt();
        let d = (nx * lx + ny * ly + nz * lz).max(0.0);
        gain * (0.42 + 0.62 * d)
    };
    let skin = move |x: f64, y: f64| scale(SKIN, shade(x, y));
    cv.fill(&g.shirt, 1.0, |x, _y| {
        scale([70.0, 92.0, 128.0], gain * (0.9 + 0.1 * ((x * 0.05).sin())))
    });
    cv.fill(&g.neck, 1.0, move |x, y| {
        scale(SKIN, 0.8 * shade(x, y - 60.0 * ry / 105.0))
    });
    for e in &g.ears {
        cv.fill(e, 1.0, move |x, y| scale(SKIN, 0.9 * shade(x, y)));
    }
    // Shadow of the jaw on the neck.
    let neck = coverage(&g.neck, width, height);
    let jaw_shadow = stroke(&g.landmarks[3..14], |_| 5.0 * rx / 80.0);
    cv.fill_clipped(&jaw_shadow, &neck, 0.45, |_, _| [60.0, 35.0, 30.0]);
    cv.fill(&g.head, 1.0, skin);
    cv.fill(&g.hair, 1.0, move |x, y| {
        scale(HAIR, 0.7 + 0.5 * shade(x, y))
    });
    // Brows.
    for b in &g.brows {
        cv.fill(b, 0.92, |_, _| scale(HAIR, gain * 0.9));
    }
    // Eyes: sclera, iris, pupil clipped to the sclera; lash line; a lid shadow.
    for k in 0..2 {
        let sclera = coverage(&g.eyes[k], width, height);
        cv.composite(&sclera, 1.0, |_, _| {
            scale([236.0, 232.0, 226.0], gain * 0.95)
        });
        cv.fill_clipped(&g.irises[k], &sclera, 1.0, |_, _| {
            scale([92.0, 64.0, 40.0], gain)
        });
        cv.fill_clipped(&g.pupils[k], &sclera, 1.0, |_, _| [18.0, 12.0, 10.0]);
        let lid = stroke(&g.upper_lids[k], |_| 0.9 * rx / 80.0);
        cv.fill(&lid, 0.9, |_, _| [45.0, 30.0, 28.0]);
        let crease: Vec<P> = g.upper_lids[k]
            .iter()
            .map(|&(x, y)| (x, y - 4.0 * ry / 105.0))
            .collect();
        let crease = stroke(&crease, |_| 0.7 * rx / 80.0);
        cv.fill(&crease, 0.25, |_, _| [120.0, 70.0, 60.0]);
    }
    // Nose: side shading, base, nostrils.
    for s in &g.nose_sides {
        cv.fill(s, 0.18, |_, _| [110.0, 70.0, 55.0]);
    }
    cv.fill(&g.nose_base, 0.22, |_, _| [150.0, 95.0, 80.0]);
    let base_line = stroke(&g.landmarks[31..36], |_| 0.6 * rx / 80.0);
    cv.fill(&base_line, 0.45, |_, _| [120.0, 70.0, 60.0]);
    for n in &g.nostrils {
        cv.fill(n, 0.9, |_, _| [70.0, 35.0, 32.0]);
    }
    // Lips: upper lip darker (faces down), lower lip with a highlight.
    let (sx, sy) = g.lip_split;
    let (hx, hy) = g.lower_lip_centre;
    let hl_r2 = (9.0 * rx / 80.0).powi(2);
    let hl_ry2 = (2.5 * ry / 105.0).powi(2);
    cv.fill(&g.lips, 1.0, move |x, y| {
        let s = shade(x, y);
        if y < sy {
            scale(LIP, 0.82 * s)
        } else {
            let d = (x - hx).powi(2) / hl_r2 + (y - hy).powi(2) / hl_ry2;
            let hl = 0.35 * (-d).exp();
            let c = scale(LIP, s);
            [
                c[0] + (255.0 - c[0]) * hl as f32,
                c[1] + (255.0 - c[1]) * hl as f32,
                c[2] + (255.0 - c[2]) * hl as f32,
            ]
        }
    });
    // The mouth opening and what shows inside it.
    let cav = coverage(&g.cavity, width, height);
    if cav.w > 0 {
        let tip_front = g.tongue_tip_front as f32;
        cv.composite(&cav, 1.0, |_, _| scale([48.0, 16.0, 20.0], gain));
        let tongue = |_x: f64, _y: f64| scale([204.0, 128.0, 132.0], gain * 0.9);
        cv.fill_clipped(&g.tongue, &cav, 1.0, tongue);
        cv.fill_clipped(&g.tongue_tip, &cav, 1.0 - tip_front, tongue);
        // Ivory with darker gaps between the incisors.
        let tooth = move |x: f64, base: f64| {
            let gapx = ((x - sx) / (5.6 * rx / 80.0)).fract().abs();
            let gap = (1.0 - (gapx - 0.5).abs() * 2.0).powi(6);
            scale([238.0, 232.0, 214.0], gain * base * (1.0 - 0.25 * gap))
        };
        cv.fill_clipped(&g.lower_teeth, &cav, 1.0, move |x, _| tooth(x, 0.85));
        cv.fill_clipped(&g.upper_teeth, &cav, 1.0, move |x, _| tooth(x + 2.8, 0.97));
        if tip_front > 0.0 {
            cv.fill_clipped(&g.tongue_tip, &cav, tip_front, |_, _| {
                scale([212.0, 134.0, 138.0], gain)
            });
        }
    }
    let lip_line = stroke(&g.inner_upper, |_| 0.35 * rx / 80.0);
    cv.fill(&lip_line, 0.35, |_, _| [80.0, 30.0, 34.0]);
    cv.to_image(light.noise, light.noise_seed)
}
