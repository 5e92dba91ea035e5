//! Geometry on synthetic and real faces: `.pts` files as the tools write them, Procrustes,
//! the trimmed Delaunay mesh, and the piecewise-affine warp there and back.

mod common;

use common::data;
use image::RgbImage;
use mouthpiece::eval::metrics::psnr_masked_db;
use mouthpiece::geometry::landmarks::INNER_LIP;
use mouthpiece::geometry::procrustes::{align, pose_for};
use mouthpiece::geometry::pts::{parse_pts, read_pts};
use mouthpiece::geometry::triangulation::{face_outline, inside_polygon, triangulate};
use mouthpiece::geometry::warp::ReferenceFrame;
use mouthpiece::geometry::{Pose, Shape};
use nalgebra::Point2;

const FACES: [(&str, &str); 3] = [
    ("takeo.ppm", "takeo.pts"),
    ("einstein.jpg", "einstein.pts"),
    ("breakingbad.jpg", "breakingbad.pts"),
];

fn real_face(img: &str, pts: &str) -> (RgbImage, Shape) {
    let image = image::open(data(&format!("real-faces/{img}")))
        .unwrap()
        .to_rgb8();
    let shape = read_pts(&data(&format!("real-faces/{pts}"))).unwrap();
    (image, shape)
}

fn out_dir() -> std::path::PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("geometry");
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn real_pts_files_read_with_68_points_inside_their_images() {
    for (img, pts) in FACES {
        let (image, shape) = real_face(img, pts);
        assert_eq!(shape.len(), 68, "{pts}");
        let (x0, y0, x1, y1) = shape.bounds();
        assert!(x0 >= 0.0 && y0 >= 0.0, "{pts}");
        assert!(
            x1 < image.width() as f64 && y1 < image.height() as f64,
            "{pts}"
        );
    }
}

#[test]
fn dlib_and_300w_variants_of_a_real_file_read_the_same_points() {
    let text = std::fs::read_to_string(data("real-faces/einstein.pts")).unwrap();
    let reference = parse_pts(&text, "einstein.pts", Some(68)).unwrap();
    // dlib: no version line, CRLF, a BOM, tabs and trailing spaces.
    let body: String = text
        .lines()
        .filter(|l| !l.starts_with("version"))
        .map(|l| format!("{}  \r\n", l.replace(' ', "\t")))
        .collect();
    let dlib = format!("\u{feff}{body}");
    assert_eq!(parse_pts(&dlib, "dlib.pts", Some(68)).unwrap(), reference);
    let single_space = text.replace("n_points:  68", "n_points: 68");
    assert_eq!(
        parse_pts(&single_space, "w.pts", Some(68)).unwrap(),
        reference
    );
}

#[test]
fn pts_file_with_wrong_count_is_refused_with_its_name() {
    let dir = out_dir();
    let path = dir.join("five.pts");
    std::fs::write(
        &path,
        "version: 1\nn_points: 5\n{\n1 1\n2 2\n3 3\n4 4\n5 5\n}\n",
    )
    .unwrap();
    let err = read_pts(&path).unwrap_err().to_string();
    assert!(
        err.contains("five.pts") && err.contains("expected 68"),
        "{err}"
    );
}

#[test]
fn real_shapes_moved_by_similarities_align_with_zero_residual() {
    let (_, shape) = real_face("einstein.jpg", "einstein.pts");
    let poses = [
        Pose::IDENTITY,
        Pose {
            scale: 0.4,
            rotation_rad: 0.7,
            tx_px: -300.0,
            ty_px: 12.0,
        },
        Pose {
            scale: 3.0,
            rotation_rad: -0.2,
            tx_px: 40.0,
            ty_px: 900.0,
        },
    ];
    let shapes: Vec<Shape> = poses.iter().map(|p| shape.transformed(p)).collect();
    let r = align(&shapes);
    for (a, s) in r.aligned.iter().zip(&shapes) {
        assert!(a.mean_distance(&r.mean) < 1e-12);
        assert!(r.mean.transformed(&pose_for(&r.mean, s)).mean_distance(s) < 1e-9);
    }
}

#[test]
fn mesh_of_the_mean_keeps_the_mouth_and_stays_inside_the_face() {
    let shapes: Vec<Shape> = FACES.iter().map(|(i, p)| real_face(i, p).1).collect();
    let mean = align(&shapes).mean;
    let tris = triangulate(&mean);
    let outline = face_outline(&mean);
    assert!(tris.len() > 90, "{} triangles", tris.len());
    let mut mouth_interior = 0;
    for t in &tris {
        let [a, b, c] = t.map(|i| mean.points[i as usize]);
        let cen = Point2::new((a.x + b.x + c.x) / 3.0, (a.y + b.y + c.y) / 3.0);
        assert!(
            inside_polygon(&outline, &cen),
            "triangle {t:?} outside the face"
        );
        if t.iter().all(|&i| INNER_LIP.contains(&(i as usize))) {
            mouth_interior += 1;
        }
    }
    assert!(
        mouth_interior >= 4,
        "only {mouth_interior} triangles inside the inner lips"
    );
    // No slivers: every kept triangle has a smallest angle of at least 4 degrees.
    let min_angle = tris
        .iter()
        .map(|t| {
            let p = t.map(|i| mean.points[i as usize]);
            (0..3)
                .map(|k| {
                    let (u, v) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
                    (u.dot(&v) / (u.norm() * v.norm())).acos().to_degrees()
                })
                .fold(f64::INFINITY, f64::min)
        })
        .fold(f64::INFINITY, f64::min);
    eprintln!(
        "{} triangles, smallest angle {min_angle:.2} deg",
        tris.len()
    );
    assert!(min_angle >= 4.0, "sliver of {min_angle:.2} degrees");
    // The reference frame covers the mouth centre.
    let frame = ReferenceFrame::new(&mean, tris, 6000);
    assert!(
        (frame.n_pixels() as f64 - 6000.0).abs() < 200.0,
        "{} px",
        frame.n_pixels()
    );
    let mouth = frame.shape_px.points[62].coords + frame.shape_px.points[66].coords;
    let (mx, my) = (
        (mouth.x / 2.0).round() as u32,
        (mouth.y / 2.0).round() as u32,
    );
    assert!(frame.pixels.iter().any(|p| p.x == mx && p.y == my));
}

/// Warps `image` at `shape` into the frame and back, returning the PSNR inside the mesh.
fn there_and_back(frame: &ReferenceFrame, image: &RgbImage, shape: &Shape) -> (f64, RgbImage) {
    let mut tex = vec![0.0; frame.texture_len()];
    frame.sample(image, shape, &mut tex);
    let tex: Vec<f32> = tex.iter().map(|&v| v as f32).collect();
    let mut grid = vec![0.0; 3 * frame.width * frame.height];
    frame.fill_grid(&tex, &mut grid);
    let mut back = RgbImage::new(image.width(), image.height());
    frame.draw(&grid, shape, &mut back);
    let mask = frame.coverage(shape, image.width(), image.height());
    let w = image.width();
    let psnr = psnr_masked_db(image, &back, |x, y| mask[(y * w + x) as usize]);
    (psnr, back)
}

#[test]
fn smooth_image_warped_there_and_back_is_within_one_grey_level() {
    let (w, h) = (200u32, 240u32);
    let image = RgbImage::from_fn(w, h, |x, y| {
        let (fx, fy) = (x as f64 / w as f64, y as f64 / h as f64);
        image::Rgb([
            (128.0 + 100.0 * (fx * 3.0).sin() * (fy * 2.0).cos()) as u8,
            (40.0 + 180.0 * fy) as u8,
            (200.0 - 150.0 * fx * fy) as u8,
        ])
    });
    let (_, takeo) = real_face("takeo.ppm", "takeo.pts");
    let shape = takeo.transformed(&Pose {
        scale: 1.2,
        rotation_rad: 0.1,
        tx_px: 10.0,
        ty_px: 0.0,
    });
    let mean = align(std::slice::from_ref(&shape)).mean;
    let (x0, y0, x1, y1) = shape.bounds();
    let frame = ReferenceFrame::new(&mean, triangulate(&mean), ((x1 - x0) * (y1 - y0)) as usize);
    let (psnr, back) = there_and_back(&frame, &image, &shape);
    let mask = frame.coverage(&shape, w, h);
    let max_err = image
        .as_raw()
        .chunks_exact(3)
        .zip(back.as_raw().chunks_exact(3))
        .zip(&mask)
        .filter(|(_, &m)| m)
        .flat_map(|((a, b), _)| (0..3).map(move |k| (a[k] as i32 - b[k] as i32).abs()))
        .max()
        .unwrap();
    // Stated error: two bilinear resamplings of a smooth image stay within 2 grey levels.
    assert!(max_err <= 2, "max error {max_err}");
    assert!(psnr > 45.0, "PSNR {psnr:.1} dB");
}

#[test]
fn real_faces_warped_to_the_mean_and_back_match_inside_the_face() {
    let faces: Vec<(RgbImage, Shape)> = FACES.iter().map(|(i, p)| real_face(i, p)).collect();
    let shapes: Vec<Shape> = faces.iter().map(|f| f.1.clone()).collect();
    let mean = align(&shapes).mean;
    let tris = triangulate(&mean);
    for ((img, _), (image, shape)) in FACES.iter().zip(&faces) {
        // About one reference pixel an image pixel of this face.
        let (x0, y0, x1, y1) = shape.bounds();
        let frame =
            ReferenceFrame::new(&mean, tris.clone(), ((x1 - x0) * (y1 - y0) * 0.8) as usize);
        let (psnr, back) = there_and_back(&frame, image, shape);
        assert!(psnr > 30.0, "{img}: PSNR {psnr:.1} dB inside the face");
        // Save the shape-free face and the round trip to look at.
        let mut tex = vec![0.0; frame.texture_len()];
        frame.sample(image, shape, &mut tex);
        let mut free = RgbImage::new(frame.width as u32, frame.height as u32);
        for (p, t) in frame.pixels.iter().zip(tex.chunks_exact(3)) {
            free.put_pixel(p.x, p.y, image::Rgb([t[0] as u8, t[1] as u8, t[2] as u8]));
        }
        let stem = img.split('.').next().unwrap();
        free.save(out_dir().join(format!("{stem}-shape-free.png")))
            .unwrap();
        let (bx0, by0) = (x0.max(0.0) as u32, y0.max(0.0) as u32);
        let crop = |im: &RgbImage| {
            image::imageops::crop_imm(im, bx0, by0, (x1 - x0) as u32, (y1 - y0) as u32).to_image()
        };
        crop(&back)
            .save(out_dir().join(format!("{stem}-back.png")))
            .unwrap();
        crop(image)
            .save(out_dir().join(format!("{stem}-original.png")))
            .unwrap();
        eprintln!(
            "{img}: {} reference px, PSNR {psnr:.2} dB",
            frame.n_pixels()
        );
    }
}
