"""Sensitivity variants around measure.py's protocol (n = 14, 35 only).
Run: python tools/menpofit/variants.py (writes $TMPDIR/variants.json)"""
import itertools, json, os, warnings
warnings.filterwarnings("ignore")
import numpy as np
import menpo.io as mio
from menpo.image import Image, BooleanImage
from menpo.shape import PointCloud, TriMesh
from menpo.transform import PiecewiseAffine
from menpo.feature import no_op
from menpofit.aam import HolisticAAM
import measure as M

def load(split, menpo_minus1):
    ims = M.load_split(split)
    if menpo_minus1:
        for im in ims:
            im.landmarks[M.GROUP] = PointCloud(im.landmarks[M.GROUP].points - 1.0)
    return ims

def run(menpo_minus1, rescale, fill, order_back):
    train, test = load("a", menpo_minus1), load("b", menpo_minus1)
    aam = HolisticAAM(train, group=M.GROUP, holistic_features=no_op, diagonal=None,
                      scales=(0.5, 1.0))
    am = aam.appearance_models[-1]; tpl = am.mean(); tmask = tpl.mask.mask
    ref = tpl.landmarks["source"]; tr = aam.transform(ref, ref); tri = tr.trilist
    acc = {}
    for im in test:
        src_im = im.rescale_to_pointcloud(aam.reference_shape, group=M.GROUP) if rescale else im
        tr.set_target(src_im.landmarks[M.GROUP])
        wp = src_im.warp_to_mask(tpl.mask, tr, warp_landmarks=False)
        x = wp.as_vector()
        pts = im.landmarks[M.GROUP].points
        mesh = TriMesh(pts, trilist=tri)
        mm = BooleanImage.init_blank((144, 176), fill=False).constrain_to_pointcloud(mesh).mask
        back = PiecewiseAffine(mesh, ref)
        real = im.pixels * 255.0
        for n in (14, 35):
            C = am.components[:n]
            r = wp.from_vector(am.mean_vector + C.T @ (C @ (x - am.mean_vector)))
            dA = M.luma(r.pixels[:, tmask] * 255) - M.luma(wp.pixels[:, tmask] * 255)
            pix = r.pixels.copy()
            pix = M.nearest_fill(pix, tmask) if fill == "nearest" else pix * tmask
            out = Image(pix).warp_to_mask(BooleanImage(mm), back, order=order_back)
            img = real.copy(); img[:, mm] = out.pixels[:, mm] * 255
            dB = (M.luma(img) - M.luma(real))[mm]
            for k, d in (("A", dA), ("B", dB)):
                acc.setdefault((k, n), []).append(((d ** 2).sum(), d.size))
    res = {}
    for (k, n), v in acc.items():
        v = np.array(v)
        res["%s%d" % (k, n)] = (round(float(M.psnr(v[:, 0].sum() / v[:, 1].sum())), 3),
                               round(float(M.psnr(v[:, 0] / v[:, 1]).mean()), 3))
    return res

rows = []
for mm1, resc, fill, order in [(False, True, "nearest", 1), (False, False, "nearest", 1),
                               (False, True, "zero", 1), (False, True, "nearest", 0),
                               (True, True, "nearest", 1), (True, False, "nearest", 1)]:
    r = run(mm1, resc, fill, order)
    rows.append(dict(menpo_minus1=mm1, rescale_to_ref=resc, fill=fill, order_back=order, **r))
    print(rows[-1], flush=True)
json.dump(rows, open(os.path.join(M.OUT, "variants.json"), "w"), indent=1)
