#!/usr/bin/env python
"""menpofit 0.7.1 HolisticAAM appearance-reconstruction baseline on carphone.

Run (from the repository root, in a Python with menpo 0.11.1 and menpofit 0.7.1; see README.md):
    python tools/menpofit/measure.py [CARPHONE_DIR [OUT_DIR]]

Train HolisticAAM (defaults: no_op features, diagonal=None, scales=(0.5, 1.0)) on
frames/a (80 RGB frames).  For each test frame in frames/b, with its TRUE landmarks:
  1. rescale the image to the AAM reference shape exactly as menpofit's fitter does
     (Image.rescale_to_pointcloud(aam.reference_shape, group)); finest scale = 1.0,
     so no further rescale;
  2. warp to the finest template's mask with the finest scale's transform
     (DifferentiablePiecewiseAffine(template.landmarks['source'], image landmarks)),
     bilinear (menpo default order=1) - the same call menpofit's AAM interface uses;
  3. project onto the first n appearance components and reconstruct;
  Metric A: luma PSNR inside the template mask (reference frame).
  Metric B: the reconstruction warped back into the ORIGINAL 176x144 frame under the
     true landmarks (piecewise affine, triangles = the model's triangulation, bilinear),
     luma PSNR over pixels whose centre is inside the triangulated mesh
     (and over the landmarks' convex hull).
"""
import glob
import os
import sys
import json
import time
import warnings

import numpy as np

warnings.filterwarnings("ignore")

import menpo
import menpofit
import menpo.io as mio
from menpo.image import Image, MaskedImage, BooleanImage
from menpo.shape import PointCloud, TriMesh
from menpo.transform import PiecewiseAffine, AlignmentUniformScale
from menpo.feature import no_op
from menpofit.aam import HolisticAAM
from scipy import ndimage
from matplotlib.path import Path

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "../../tests/data/real-video/carphone")
OUT = sys.argv[2] if len(sys.argv) > 2 else os.environ.get("TMPDIR", "/tmp")
os.makedirs(OUT, exist_ok=True)
GROUP = "PTS"
N_LIST = [5, 10, 14, 20, 30, 35, 50, 79]


def read_pts_0based(path):
    """Parse an iBUG .pts whose coordinates are 0-based pixel (x y); return menpo
    PointCloud in menpo's (y, x) order WITHOUT menpo's 1-based '-1' correction."""
    with open(path) as f:
        lines = f.read().split("\n")
    start = lines.index("{") + 1
    end = lines.index("}")
    xy = np.array([[float(v) for v in l.split()] for l in lines[start:end]])
    assert xy.shape == (68, 2), xy.shape
    return PointCloud(xy[:, ::-1].copy())  # (y, x)


def load_split(split):
    frames = sorted(glob.glob(os.path.join(DATA, "frames", split, "*.png")))
    images = []
    for fp in frames:
        stem = os.path.splitext(os.path.basename(fp))[0]
        im = mio.import_image(fp, normalize=True)  # float in [0,1], RGB
        assert im.n_channels == 3 and im.shape == (144, 176)
        im.landmarks[GROUP] = read_pts_0based(
            os.path.join(DATA, "landmarks", split, stem + ".pts"))
        im.stem = stem
        images.append(im)
    return images


def luma(rgb_chw):
    """rgb (3, ...) on 0-255 scale -> luma (...)."""
    return 0.299 * rgb_chw[0] + 0.587 * rgb_chw[1] + 0.114 * rgb_chw[2]


def psnr(mse):
    return 10.0 * np.log10(255.0 ** 2 / mse)


def to_viewer(rgb255):
    return np.clip(np.round(rgb255), 0, 255)


def nearest_fill(pixels, mask):
    """Fill pixels outside mask with the nearest in-mask pixel's value (so that a
    bilinear sample near the mask edge never mixes in undefined / zero texels)."""
    idx = ndimage.distance_transform_edt(~mask, return_distances=False,
                                         return_indices=True)
    return pixels[:, idx[0], idx[1]]


def main():
    t0 = time.time()
    info = {"menpo": menpo.__version__, "menpofit": menpofit.__version__,
            "numpy": np.__version__, "python": sys.version.split()[0]}
    import scipy, sklearn
    info["scipy"] = scipy.__version__
    info["sklearn"] = sklearn.__version__

    train = load_split("a")
    test = load_split("b")
    print("train", len(train), "test", len(test))

    # ---- landmark convention check -------------------------------------------
    f0 = os.path.join(DATA, "landmarks", "b", test[0].stem + ".pts")
    menpo_lm = mio.import_landmark_file(f0)["PTS"]
    mine = test[0].landmarks[GROUP].points
    raw = np.loadtxt(f0, skiprows=3, max_rows=68)
    check = {
        "file_first_point_xy": raw[0].tolist(),
        "ours_first_point_yx": mine[0].tolist(),
        "menpo_importer_first_point_yx": menpo_lm.points[0].tolist(),
        "menpo_importer_minus_ours(max abs diff from -1)":
            float(np.abs(menpo_lm.points - mine + 1.0).max()),
    }
    print("landmark check", check)

    # ---- train ---------------------------------------------------------------
    aam = HolisticAAM(train, group=GROUP, holistic_features=no_op, diagonal=None,
                      scales=(0.5, 1.0), verbose=False)
    t_train = time.time() - t0
    am = aam.appearance_models[-1]
    template = am.mean()
    tmask = template.mask.mask  # (H, W) bool
    ref_lms = template.landmarks["source"]
    # the transform the model/fitter use (source = reference-frame landmarks)
    interface_tr = aam.transform(ref_lms, ref_lms)
    trilist = interface_tr.trilist
    n_comp_avail = am.n_components
    print(aam)

    # reference-shape size vs faces
    rs = aam.reference_shape
    def size(pc):
        r = pc.range()
        return {"h": float(r[0]), "w": float(r[1]), "diag": float(np.hypot(*r)),
                "norm": float(pc.norm())}
    face_sizes_test = [size(im.landmarks[GROUP]) for im in test]
    face_sizes_train = [size(im.landmarks[GROUP]) for im in train]
    scales_test = [float(AlignmentUniformScale(im.landmarks[GROUP], rs).as_vector())
                   for im in test]
    geo = {
        "reference_shape": size(rs),
        "train_face_diag_mean": float(np.mean([s["diag"] for s in face_sizes_train])),
        "test_face_diag_mean": float(np.mean([s["diag"] for s in face_sizes_test])),
        "test_face_h_mean": float(np.mean([s["h"] for s in face_sizes_test])),
        "test_face_w_mean": float(np.mean([s["w"] for s in face_sizes_test])),
        "test_rescale_factor_min": min(scales_test),
        "test_rescale_factor_max": max(scales_test),
        "test_rescale_factor_mean": float(np.mean(scales_test)),
        "template_shape_HW": list(template.shape),
        "template_mask_pixels": int(tmask.sum()),
        "n_triangles": int(len(trilist)),
        "appearance_components_available": int(n_comp_avail),
        "appearance_model_dims": int(am.n_features),
        "coarse_template_mask_pixels": int(aam.appearance_models[0].mean().mask.n_true()),
        "coarse_components": int(aam.appearance_models[0].n_components),
    }
    print(json.dumps(geo, indent=1))

    comps_all = am.components  # (n_comp, d) orthonormal rows
    mean_vec = am.mean_vector
    n_list = [n for n in N_LIST if n <= n_comp_avail]
    if n_comp_avail not in n_list:
        n_list.append(n_comp_avail)

    # accumulators: key -> list of (sse, npix) per frame
    keys = []
    acc = {}
    def add(key, sse, npix):
        if key not in acc:
            acc[key] = []
            keys.append(key)
        acc[key].append((sse, npix))

    H, W = 144, 176
    yy, xx = np.mgrid[0:H, 0:W]
    pix_centres = np.stack([yy.ravel(), xx.ravel()], 1).astype(float)
    cross_checked = False
    mesh_counts, hull_counts, hull_not_mesh_counts = [], [], []

    for fi, im in enumerate(test):
        # 1. rescale to reference shape, as menpofit's fitter._prepare_image does
        tmp = im.rescale_to_pointcloud(aam.reference_shape, group=GROUP)
        lms_scaled = tmp.landmarks[GROUP]
        # 2. shape-free texture, as the AAM interface warps (warp_landmarks=False)
        interface_tr.set_target(lms_scaled)
        warped = tmp.warp_to_mask(template.mask, interface_tr, warp_landmarks=False)
        x = warped.as_vector()  # masked pixels, all channels
        real_ref255 = warped.pixels[:, tmask] * 255.0  # (3, P)

        # image-space masks (original frame, true landmarks)
        orig_pts = im.landmarks[GROUP].points
        mesh_in_img = TriMesh(orig_pts, trilist=trilist)
        mmask = BooleanImage.init_blank((H, W), fill=False).constrain_to_pointcloud(
            mesh_in_img, point_in_pointcloud="pwa").mask
        # convex hull of landmarks, boundary-inclusive (pixel centre inside or on edge)
        from scipy.spatial import ConvexHull
        hull = ConvexHull(orig_pts)
        eq = hull.equations  # a*y + b*x + c <= 0 inside
        hmask = (pix_centres @ eq[:, :2].T + eq[:, 2] <= 1e-9).all(1).reshape(H, W)
        mesh_counts.append(int(mmask.sum()))
        hull_counts.append(int(hmask.sum()))
        hull_not_mesh_counts.append(int((hmask & ~mmask).sum()))
        # transform from original-frame coords -> reference-frame coords
        back_tr = PiecewiseAffine(mesh_in_img, ref_lms)
        real_img255 = im.pixels * 255.0  # (3,H,W), exact uint8 values
        real_luma = luma(real_img255)

        def image_space(recon_pixels_ref):
            """recon_pixels_ref: (3, h, w) reference-frame image (mask area valid).
            Returns (3, H, W) array: reconstruction inside mesh, real frame elsewhere."""
            filled = nearest_fill(recon_pixels_ref, tmask)
            src = Image(filled, copy=False)
            out = src.warp_to_mask(BooleanImage(mmask), back_tr, order=1)
            res = real_img255.copy()
            res[:, mmask] = out.pixels[:, mmask] * 255.0
            return res

        variants = {}
        for n in n_list:
            C = comps_all[:n]
            w = C @ (x - mean_vec)
            rvec = mean_vec + C.T @ w
            if not cross_checked and n == 14:
                am.n_active_components = 14
                ref_rec = am.reconstruct(warped).as_vector()
                am.n_active_components = n_comp_avail
                assert np.allclose(ref_rec, rvec, atol=1e-8)
                cross_checked = True
            variants["n=%d" % n] = rvec
        variants["identity (warped real texture)"] = x  # resampling ceiling for B
        variants["mean only (n=0)"] = mean_vec.copy()

        for name, vec in variants.items():
            rec_img = warped.from_vector(vec)
            rec_ref255 = rec_img.pixels[:, tmask] * 255.0
            # ---- Metric A: reference frame, inside template mask ----------------
            for clip_name, r in (("float", rec_ref255), ("uint8", to_viewer(rec_ref255))):
                d = luma(r) - luma(real_ref255)
                add(("A", name, clip_name, "template mask"), float((d ** 2).sum()), d.size)
            # ---- Metric B: original frame -------------------------------------
            rec_pix = rec_img.pixels.copy()
            img = image_space(rec_pix)  # float, 0-255
            for clip_name, r in (("float", img), ("uint8", to_viewer(img))):
                d = luma(r) - real_luma
                add(("B", name, clip_name, "mesh"), float((d[mmask] ** 2).sum()),
                    int(mmask.sum()))
                # hull: pixels of the hull outside the mesh carry the real frame (error 0)
                add(("B", name, clip_name, "hull"), float((d[hmask] ** 2).sum()),
                    int(hmask.sum()))
        if fi == 0:
            # save a visual check: frame with landmarks + image-space reconstruction n=14
            import matplotlib
            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
            fig, ax = plt.subplots(1, 3, figsize=(12, 3.6))
            ax[0].imshow(np.clip(im.pixels.transpose(1, 2, 0), 0, 1), interpolation="nearest")
            ax[0].plot(orig_pts[:, 1], orig_pts[:, 0], "r.", ms=3)
            ax[0].triplot(orig_pts[:, 1], orig_pts[:, 0], trilist, lw=0.3, color="y")
            ax[0].set_title("frame b/%s + 0-based landmarks" % im.stem)
            rec14 = warped.from_vector(variants["n=14"])
            img14 = image_space(rec14.pixels.copy())
            ax[1].imshow(to_viewer(img14).transpose(1, 2, 0).astype(np.uint8),
                         interpolation="nearest")
            ax[1].set_title("n=14 recon pasted in mesh")
            ax[2].imshow(np.clip(warped.pixels.transpose(1, 2, 0), 0, 1) * tmask[..., None],
                         interpolation="nearest")
            rl = ref_lms.points
            ax[2].plot(rl[:, 1], rl[:, 0], "r.", ms=3)
            ax[2].set_title("warped texture (ref frame)")
            fig.savefig(os.path.join(OUT, "check.png"), dpi=110)
            plt.close(fig)

    # ---- report ----------------------------------------------------------------
    rows = []
    for key in keys:
        v = np.array(acc[key])
        pooled = psnr(v[:, 0].sum() / v[:, 1].sum())
        per = psnr(v[:, 0] / v[:, 1])
        rows.append({"metric": key[0], "recon": key[1], "values": key[2],
                     "region": key[3], "pooled_psnr": float(pooled),
                     "mean_frame_psnr": float(per.mean()),
                     "min_frame_psnr": float(per.min()),
                     "max_frame_psnr": float(per.max()),
                     "pixels_per_frame_mean": float(v[:, 1].mean())})
    geo["image_mesh_pixels_mean"] = float(np.mean(mesh_counts))
    geo["image_hull_pixels_mean"] = float(np.mean(hull_counts))
    geo["image_hull_not_mesh_pixels_mean"] = float(np.mean(hull_not_mesh_counts))
    geo["image_hull_not_mesh_pixels_max"] = int(np.max(hull_not_mesh_counts))
    result = {"versions": info, "landmark_check": check, "geometry": geo,
              "train_seconds": t_train, "total_seconds": time.time() - t0,
              "rows": rows}
    with open(os.path.join(OUT, "results.json"), "w") as f:
        json.dump(result, f, indent=1)
    print("%-2s %-32s %-6s %-14s %8s %8s %7s %7s %7s" % (
        "M", "recon", "vals", "region", "pooled", "meanfr", "min", "max", "pix"))
    for r in rows:
        print("%-2s %-32s %-6s %-14s %8.3f %8.3f %7.2f %7.2f %7.0f" % (
            r["metric"], r["recon"], r["values"], r["region"], r["pooled_psnr"],
            r["mean_frame_psnr"], r["min_frame_psnr"], r["max_frame_psnr"],
            r["pixels_per_frame_mean"]))
    print(json.dumps(geo, indent=1))
    print("done in %.1fs" % (time.time() - t0))


if __name__ == "__main__":
    main()
