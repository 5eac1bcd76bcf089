"""The makeup of a synthetic case at corresponding landmarks: A's against the truth's.

    ~/.venvs/peers/bin/python scripts/landmark_makeup.py CASE_NAME [CASE_NAME ...]

Any warp that maps landmarks onto landmarks (ours does, DESIGN.md "Landmarks, regions,
warp") puts A's landmark k on B's landmark k. There, with the true specular layers taken
off (spec_A.exr, spec_B.exr where the case has them), the paper's ratio transfer (Eq. 1,
γ = 1) gives exactly `B · A*/A`, whatever the mask, the fill or the warp between
landmarks. This prints, for the landmarks nearest each of the case's spots (moles and
highlights, case.json), A's ratio A*/A at A's landmark, the truth's ratio truth/B at
B's, and the mean ΔE00 over a 5×5 patch at B's landmark between `B · (A*/A)` and the
truth: the error that remains there with a perfect highlight split. A ratio that differs
between the two faces means the case's truth does not put the same makeup on the same
point of the face (a blush disk drawn in image space that covers B's nose in a turned
face, a paint layer over a darker nose), which no correspondence-based transfer can
follow. The last line per case is the same error at the nose and jaw landmarks on B's
face (27–35, 0–16; not the eyes, brows or lips), for scale.

ΔE00 as shared/tools/evaluate.py takes it (white = 4 × the truth's face median luminance).
Needs the shared scorer beside the repository (../shared/tools or /work/shared/tools).
"""
import os
import sys
import numpy as np

from shared_tools import shared  # puts shared/tools on sys.path
import colour
import facelib as fl
from evaluate import to_lab

HALF = 2  # 5×5 patches
NEAR_PX = 8.0  # a spot's landmark: within max(NEAR_PX, NEAR_RADII · radius)
NEAR_RADII = 1.5
SKIN_LANDMARKS = list(range(0, 17)) + list(range(27, 36))  # jaw and nose, iBUG 68
SPOT_KINDS = [("leak", "a_moles"), ("bmole", "b_moles"), ("aspec", "a_spec"), ("bspec", "b_spec")]


def layer(case_dir, name, shape):
    p = os.path.join(case_dir, name + ".exr")
    return fl.read_exr(p) if os.path.isfile(p) else np.zeros(shape)


def patch(img, p):
    x, y = int(round(p[0])), int(round(p[1]))
    return img[y - HALF:y + HALF + 1, x - HALF:x + HALF + 1].reshape(-1, 3)


def main():
    if len(sys.argv) < 2:
        raise SystemExit(__doc__)
    for name in sys.argv[1:]:
        case_dir = os.path.join(shared, "data", "synthetic", name)
        case = fl.load_json(case_dir + "/case.json")
        a, b = fl.read_exr(case_dir + "/A.exr"), fl.read_exr(case_dir + "/B.exr")
        truth = fl.read_exr(case_dir + "/truth.exr")
        sa, sb = layer(case_dir, "spec_A", a.shape), layer(case_dir, "spec_B", b.shape)
        a, a_star = a - sa, fl.read_exr(case_dir + "/Astar.exr") - sa
        pa, pb = fl.read_pts(case_dir + "/A.pts"), fl.read_pts(case_dir + "/B.pts")
        off_face = (fl.region_masks(a.shape, pa)["face"] == 0) & (a.min(-1) > 1e-3)
        gain = np.median(a_star[off_face] / a[off_face], axis=0)
        a_star = a_star / gain
        b, truth = b - sb, truth - sb
        face = fl.region_masks(truth.shape, pb)["face"] > 0
        white = 4.0 * np.median(fl.luminance(truth)[face])

        def at(k):
            """(A*/A at A's k, truth/B at B's k, ΔE00 of B·A*/A against the truth at B's k)."""
            ra = (patch(a_star, pa[k]) / np.maximum(patch(a, pa[k]), 1e-6)).mean(0)
            bp, tp = patch(b, pb[k]), patch(truth, pb[k])
            rt = (tp / np.maximum(bp, 1e-6)).mean(0)
            de = colour.delta_E(to_lab(bp * ra, white), to_lab(tp, white), method="CIE 2000")
            return ra, rt, float(np.mean(de))

        print("%s: before/after gain (median A*/A off the face) %s" % (name, np.round(gain, 3)))
        r0 = case.get("mole_radius_b", 3.0)
        for kind, key in SPOT_KINDS:
            for s in case.get(key) or []:
                d = np.hypot(pb[:, 0] - s[0], pb[:, 1] - s[1])
                k = int(d.argmin())
                if d[k] > max(NEAR_PX, NEAR_RADII * (s[2] if len(s) > 2 else r0)):
                    continue
                ra, rt, de = at(k)
                print("%s %s (%.0f, %.0f): landmark %d at %.1f px; A*/A %s, truth/B %s; ΔE00 %.3f"
                      % (name, kind, s[0], s[1], k, d[k], np.round(ra, 3), np.round(rt, 3), de))
        inside = [k for k in SKIN_LANDMARKS if face[int(round(pb[k][1])), int(round(pb[k][0]))]]
        des = [at(k)[2] for k in inside]
        print("%s %d nose and jaw landmarks on the face: ΔE00 median %.3f, 90th percentile %.3f"
              % (name, len(inside), np.median(des), np.percentile(des, 90)))


if __name__ == "__main__":
    main()
