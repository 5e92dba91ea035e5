//! The face's geometry: articulators and nuisance state → the 68 iBUG landmarks and the
//! outlines the painter fills. Landmarks are control points of the very splines that are
//! drawn, so they lie exactly on the drawn features.
//!
//! The face is built in a reference frame (units ≈ pixels of a 360×288 frame, origin near the
//! nose tip, y down) and mapped to the image by the head pose.

use super::articulators::Articulators;
use super::raster::{ellipse, spline, P};
use crate::geometry::{Pose, Shape};

/// Everything that sets one frame's geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceState {
    /// The articulators.
    pub art: Articulators,
    /// 0 = eyes open, 1 = closed.
    pub blink: f64,
    /// Eyebrow raise in [0, 1].
    pub brow_raise: f64,
    /// Gaze offset of the irises in reference units.
    pub gaze: (f64, f64),
    /// Reference frame → image pixels.
    pub pose: Pose,
}

/// Outlines of one frame in image pixels, plus the landmarks.
#[derive(Clone, Debug)]
pub struct FaceGeometry {
    /// The 68 iBUG landmarks, pixels.
    pub landmarks: Vec<P>,
    /// Outline of the head.
    pub head: Vec<P>,
    /// Outline of the hair.
    pub hair: Vec<P>,
    /// Outlines of the ears.
    pub ears: [Vec<P>; 2],
    /// Outline of the neck.
    pub neck: Vec<P>,
    /// Outline of the shirt.
    pub shirt: Vec<P>,
    /// Outlines of the brows.
    pub brows: [Vec<P>; 2],
    /// Sclera outlines (upper lid spline then lower lid spline).
    pub eyes: [Vec<P>; 2],
    /// Upper lid lines (for the lash line stroke).
    pub upper_lids: [Vec<P>; 2],
    /// Outlines of the irises.
    pub irises: [Vec<P>; 2],
    /// Outlines of the pupils.
    pub pupils: [Vec<P>; 2],
    /// Outline of the base of the nose.
    pub nose_base: Vec<P>,
    /// Outlines of the nostrils.
    pub nostrils: [Vec<P>; 2],
    /// The sides of the nose.
    pub nose_sides: [Vec<P>; 2],
    /// Outer lip margin (closed).
    pub lips: Vec<P>,
    /// The mouth opening: inner lip margin (closed; degenerate when the lips touch).
    pub cavity: Vec<P>,
    /// Outline of the upper teeth.
    pub upper_teeth: Vec<P>,
    /// Outline of the lower teeth.
    pub lower_teeth: Vec<P>,
    /// Outline of the tongue.
    pub tongue: Vec<P>,
    /// Outline of the tongue tip.
    pub tongue_tip: Vec<P>,
    /// Whether the tongue tip is between the teeth (drawn in front of them).
    pub tongue_tip_front: f64,
    /// Image-space y of the boundary between upper and lower lip at the mouth centre, and the
    /// lower lip's centre (for the highlight); the head's centre and radii for shading.
    pub lip_split: P,
    /// Centre of the lower lip (for its highlight).
    pub lower_lip_centre: P,
    /// Centre of the head's ellipse.
    pub head_centre: P,
    /// Radii of the head's ellipse, pixels.
    pub head_radii: (f64, f64),
    /// Inner-lip splines separately (upper 60→64, lower 64→60), for tests.
    pub inner_upper: Vec<P>,
    /// Inner margin of the lower lip.
    pub inner_lower: Vec<P>,
}

/// Neutral mouth line height in the reference frame.
const MOUTH_Y: f64 = 40.0;
/// Upper incisor edge (fixed to the skull).
const UPPER_TEETH_EDGE_Y: f64 = MOUTH_Y + 1.5;

fn lerp(a: f64, b: f64, t: f64) -> f64 {
    a + (b - a) * t
}

/// The mouth landmarks 48–67 and the teeth/tongue outlines in the reference frame.
struct Mouth {
    outer: [P; 12],
    inner: [P; 8],
    upper_teeth: Vec<P>,
    lower_teeth: Vec<P>,
    tongue: Vec<P>,
    tongue_tip: Vec<P>,
    tip_front: f64,
}

fn mouth(a: &Articulators) -> Mouth {
    let round = (-a.lip_spread).max(0.0);
    let spread = a.lip_spread.max(0.0);
    let w = 26.0 * (1.0 + 0.14 * spread - 0.27 * round) - 1.5 * a.jaw_open;
    let wi = w - 2.5 - 4.0 * round;
    let gap = 18.0 * a.lip_aperture;
    let y_ui = MOUTH_Y - 0.25 * gap - 1.6 * a.teeth_visibility;
    let y_li_free = y_ui + gap;
    let y_li = lerp(y_li_free, UPPER_TEETH_EDGE_Y + 0.6, a.lower_lip_to_teeth).max(y_ui);
    let y_c = y_ui + 0.4 * (y_li - y_ui);
    let p = 0.65 - 0.25 * round;
    let shape = |x: f64, half: f64| (1.0 - (x / half).powi(2)).max(0.0).powf(p);
    let up_in = |x: f64| y_c - (y_c - y_ui) * shape(x, wi);
    let lo_in = |x: f64| y_c + (y_li - y_c) * shape(x, wi);
    let th_u = 7.5 + 2.0 * a.lip_protrusion;
    let th_l = 9.5 + 2.0 * a.lip_protrusion - 3.5 * a.lower_lip_to_teeth;
    let prof = |x: f64| (1.0 - (x / w).powi(2)).max(0.0).sqrt();
    let corner_y = y_c + 0.5;
    let xs_u = [-0.62 * w, -0.28 * w, 0.0, 0.28 * w, 0.62 * w];
    let bow = [0.95, 1.12, 0.92, 1.12, 0.95];
    let mut outer = [(0.0, 0.0); 12];
    outer[0] = (-w, corner_y);
    for k in 0..5 {
        let x = xs_u[k];
        outer[1 + k] = (x, up_in(x).min(y_c) - th_u * prof(x) * bow[k]);
    }
    outer[6] = (w, corner_y);
    let xs_l = [0.62 * w, 0.3 * w, 0.0, -0.3 * w, -0.62 * w];
    for k in 0..5 {
        let x = xs_l[k];
        outer[7 + k] = (x, lo_in(x).max(y_c) + th_l * prof(x));
    }
    let inner = [
        (-wi, y_c),
        (-0.5 * wi, up_in(-0.5 * wi)),
        (0.0, y_ui),
        (0.5 * wi, up_in(0.5 * wi)),
        (wi, y_c),
        (0.5 * wi, lo_in(0.5 * wi)),
        (0.0, y_li),
        (-0.5 * wi, lo_in(-0.5 * wi)),
    ];
    // Teeth: upper fixed to the skull, lower carried by the jaw.
    let ut_hw = 17.0;
    let mut upper_teeth = Vec::new();
    for k in 0..=12 {
        let x = -ut_hw + 2.0 * ut_hw * k as f64 / 12.0;
        upper_teeth.push((x, UPPER_TEETH_EDGE_Y - 1.8 * (x / ut_hw).powi(2)));
    }
    upper_teeth.push((ut_hw, MOUTH_Y - 12.0));
    upper_teeth.push((-ut_hw, MOUTH_Y - 12.0));
    let lower_teeth_y = MOUTH_Y + 1.5 + 9.0 * a.jaw_open;
    let lt_hw = 15.0;
    let mut lower_teeth = Vec::new();
    for k in 0..=12 {
        let x = -lt_hw + 2.0 * lt_hw * k as f64 / 12.0;
        lower_teeth.push((x, lower_teeth_y + 1.5 * (x / lt_hw).powi(2)));
    }
    lower_teeth.push((lt_hw, lower_teeth_y + 12.0));
    lower_teeth.push((-lt_hw, lower_teeth_y + 12.0));
    let tongue = ellipse((0.0, lower_teeth_y + 4.0), 19.0, 6.5, 0.0, 28);
    let tip_top = lerp(lower_teeth_y - 1.0, UPPER_TEETH_EDGE_Y - 1.0, a.tongue_tip);
    let tip_h = 4.0 + 0.5 * (lower_teeth_y - tip_top).max(0.0);
    let tongue_tip = ellipse((0.0, tip_top + tip_h), 9.5, tip_h, 0.0, 24);
    Mouth {
        outer,
        inner,
        upper_teeth,
        lower_teeth,
        tongue,
        tongue_tip,
        tip_front: ((a.tongue_tip - 0.6) / 0.3).clamp(0.0, 1.0),
    }
}

const JAW_REF: [P; 17] = [
    (-78.0, -38.0),
    (-77.0, -20.0),
    (-75.0, -2.0),
    (-71.0, 16.0),
    (-65.0, 33.0),
    (-56.0, 48.0),
    (-43.0, 61.0),
    (-24.0, 70.0),
    (0.0, 74.0),
    (24.0, 70.0),
    (43.0, 61.0),
    (56.0, 48.0),
    (65.0, 33.0),
    (71.0, 16.0),
    (75.0, -2.0),
    (77.0, -20.0),
    (78.0, -38.0),
];

/// Builds the geometry of one frame.
pub fn geometry(st: &FaceState) -> FaceGeometry {
    let a = st.art;
    let m = mouth(&a);
    let mut lm: Vec<P> = Vec::with_capacity(68);
    // Jaw 0–16: the chin drops with the jaw.
    for (i, &(x, y)) in JAW_REF.iter().enumerate() {
        let wgt = (1.0 - (i as f64 - 8.0).abs() / 8.0).max(0.0).powf(0.8);
        lm.push((
            x * (1.0 - 0.02 * a.jaw_open * wgt),
            y + 14.0 * a.jaw_open * wgt,
        ));
    }
    // Brows 17–26 (upper edge).
    let brow_r = [
        (-62.0, -55.0),
        (-52.0, -62.0),
        (-40.0, -65.0),
        (-28.0, -63.0),
        (-16.0, -58.0),
    ];
    let lift = 4.0 * st.brow_raise;
    for &(x, y) in &brow_r {
        lm.push((x, y - lift * (1.0 - (x + 16.0).abs() / 120.0)));
    }
    for &(x, y) in brow_r.iter().rev() {
        lm.push((-x, y - lift * (1.0 - (x + 16.0).abs() / 120.0)));
    }
    // Nose 27–35.
    for &(x, y) in &[
        (0.0, -40.0),
        (0.0, -27.0),
        (0.0, -14.0),
        (0.0, -2.0),
        (-13.0, 8.0),
        (-7.0, 11.0),
        (0.0, 13.0),
        (7.0, 11.0),
        (13.0, 8.0),
    ] {
        lm.push((x, y));
    }
    // Eyes 36–47: outer/inner corners, upper lid (blinks), lower lid.
    let bl = st.blink.clamp(0.0, 1.0);
    let eye = |cx: f64, mirror: bool| -> [P; 6] {
        let s = if mirror { -1.0 } else { 1.0 };
        let lower = |dx: f64| -40.0 + 5.0 - 0.3 * dx.abs() / 5.0;
        let upper = |dx: f64, low: f64| lerp(-46.5 + 0.3 * dx.abs() / 5.0, low - 0.4, bl);
        let pts_x = [-15.0, -5.0, 5.0, 15.0, 5.0, -5.0];
        let mut out = [(0.0, 0.0); 6];
        for (k, &dx0) in pts_x.iter().enumerate() {
            let dx = s * dx0;
            let y = match k {
                0 | 3 => -40.0,
                1 | 2 => upper(dx0, lower(dx0)),
                _ => lower(dx0),
            };
            out[k] = (cx + dx, y);
        }
        out
    };
    let er = eye(-38.0, false);
    let el = eye(38.0, false);
    // iBUG left eye (42–47) starts at the inner corner: mirror of the right eye's order.
    lm.extend_from_slice(&er);
    lm.extend_from_slice(&el);
    lm.extend_from_slice(&m.outer);
    lm.extend_from_slice(&m.inner);
    debug_assert_eq!(lm.len(), 68);

    let tr = |p: &P| {
        let q = st.pose.apply(&nalgebra::Point2::new(p.0, p.1));
        (q.x, q.y)
    };
    let trv = |v: &[P]| v.iter().map(tr).collect::<Vec<P>>();

    // Head: jaw landmarks then a forehead arc.
    let mut head_ctrl: Vec<P> = lm[0..17].to_vec();
    head_ctrl.extend_from_slice(&[
        (76.0, -62.0),
        (62.0, -96.0),
        (32.0, -114.0),
        (0.0, -119.0),
        (-32.0, -114.0),
        (-62.0, -96.0),
        (-76.0, -62.0),
    ]);
    let head = spline_closed_through(&head_ctrl);
    let hair_ctrl = [
        (-80.0, -50.0),
        (-74.0, -72.0),
        (-50.0, -86.0),
        (-12.0, -90.0),
        (30.0, -88.0),
        (62.0, -80.0),
        (80.0, -50.0),
        (90.0, -70.0),
        (84.0, -106.0),
        (48.0, -132.0),
        (0.0, -138.0),
        (-48.0, -132.0),
        (-84.0, -106.0),
        (-90.0, -70.0),
    ];
    let hair = spline(&hair_ctrl, true, 5);
    let ears = [
        ellipse((-79.0, -22.0), 8.0, 19.0, 0.1, 24),
        ellipse((79.0, -22.0), 8.0, 19.0, -0.1, 24),
    ];
    let neck = vec![(-44.0, 30.0), (44.0, 30.0), (52.0, 125.0), (-52.0, 125.0)];
    let shirt = spline(
        &[
            (-200.0, 200.0),
            (-190.0, 140.0),
            (-110.0, 112.0),
            (-40.0, 118.0),
            (0.0, 132.0),
            (40.0, 118.0),
            (110.0, 112.0),
            (190.0, 140.0),
            (200.0, 200.0),
        ],
        true,
        4,
    );
    // Brows: upper edge through the landmarks, lower edge a tapered offset.
    let brow = |r: std::ops::Range<usize>, inner_first: bool| {
        let top = spline(&lm[r], false, 4);
        let n = top.len();
        let mut poly = top.clone();
        for (i, &(x, y)) in top.iter().enumerate().rev() {
            let u = i as f64 / (n - 1) as f64;
            let u_inner = if inner_first { 1.0 - u } else { u };
            poly.push((x, y + 2.2 + 2.6 * u_inner));
        }
        poly
    };
    let brows = [brow(17..22, false), brow(22..27, true)];
    let eye_poly = |e: &[P]| {
        let mut up = spline(&[e[0], e[1], e[2], e[3]], false, 5);
        let lo = spline(&[e[3], e[4], e[5], e[0]], false, 5);
        up.pop();
        let mut poly = up.clone();
        poly.extend_from_slice(&lo[..lo.len() - 1]);
        (poly, spline(&[e[0], e[1], e[2], e[3]], false, 5))
    };
    let (er_poly, er_lid) = eye_poly(&lm[36..42]);
    let (el_poly, el_lid) = eye_poly(&lm[42..48]);
    let iris_r = 6.2;
    let irises = [
        ellipse(
            (-38.0 + st.gaze.0, -40.5 + st.gaze.1),
            iris_r,
            iris_r,
            0.0,
            24,
        ),
        ellipse(
            (38.0 + st.gaze.0, -40.5 + st.gaze.1),
            iris_r,
            iris_r,
            0.0,
            24,
        ),
    ];
    let pupils = [
        ellipse((-38.0 + st.gaze.0, -40.5 + st.gaze.1), 2.6, 2.6, 0.0, 16),
        ellipse((38.0 + st.gaze.0, -40.5 + st.gaze.1), 2.6, 2.6, 0.0, 16),
    ];
    let mut nose_base = spline(&lm[31..36], false, 4);
    nose_base.extend_from_slice(&[
        (10.0, 2.0),
        (5.0, -4.0),
        (0.0, -6.0),
        (-5.0, -4.0),
        (-10.0, 2.0),
    ]);
    let nostrils = [
        ellipse((-7.5, 8.6), 3.6, 1.8, 0.25, 16),
        ellipse((7.5, 8.6), 3.6, 1.8, -0.25, 16),
    ];
    let nose_sides = [
        vec![(-6.0, -36.0), (-3.5, -36.0), (-8.0, 2.0), (-12.5, 4.0)],
        vec![(6.0, -36.0), (3.5, -36.0), (8.0, 2.0), (12.5, 4.0)],
    ];
    // Lips: upper and lower outer splines meeting at sharp corners.
    let o = &lm[48..60];
    let up = spline(&o[0..7], false, 5);
    let lo = spline(&[o[6], o[7], o[8], o[9], o[10], o[11], o[0]], false, 5);
    let mut lips = up.clone();
    lips.pop();
    lips.extend_from_slice(&lo[..lo.len() - 1]);
    let inn = &lm[60..68];
    let iu = spline(&inn[0..5], false, 5);
    let il = spline(&[inn[4], inn[5], inn[6], inn[7], inn[0]], false, 5);
    let mut cavity = iu.clone();
    cavity.pop();
    cavity.extend_from_slice(&il[..il.len() - 1]);
    let lip_split = (0.0, 0.5 * (inn[2].1 + inn[6].1));
    let lower_lip_centre = (0.0, 0.5 * (inn[6].1 + o[9].1));
    let s = st.pose.scale;
    FaceGeometry {
        landmarks: trv(&lm),
        head: trv(&head),
        hair: trv(&hair),
        ears: [trv(&ears[0]), trv(&ears[1])],
        neck: trv(&neck),
        shirt: trv(&shirt),
        brows: [trv(&brows[0]), trv(&brows[1])],
        eyes: [trv(&er_poly), trv(&el_poly)],
        upper_lids: [trv(&er_lid), trv(&el_lid)],
        irises: [trv(&irises[0]), trv(&irises[1])],
        pupils: [trv(&pupils[0]), trv(&pupils[1])],
        nose_base: trv(&nose_base),
        nostrils: [trv(&nostrils[0]), trv(&nostrils[1])],
        nose_sides: [trv(&nose_sides[0]), trv(&nose_sides[1])],
        lips: trv(&lips),
        cavity: trv(&cavity),
        upper_teeth: trv(&m.upper_teeth),
        lower_teeth: trv(&m.lower_teeth),
        tongue: trv(&m.tongue),
        tongue_tip: trv(&m.tongue_tip),
        tongue_tip_front: m.tip_front,
        lip_split: tr(&lip_split),
        lower_lip_centre: tr(&lower_lip_centre),
        head_centre: tr(&(0.0, -20.0)),
        head_radii: (80.0 * s, 105.0 * s),
        inner_upper: trv(&iu),
        inner_lower: trv(&il),
    }
}

fn spline_closed_through(ctrl: &[P]) -> Vec<P> {
    spline(ctrl, true, 4)
}

/// The 68 landmarks of a frame as a `Shape` (image pixels).
pub fn landmarks(st: &FaceState) -> Shape {
    Shape::from_xy(&geometry(st).landmarks)
}
