"""Mean CIEDE2000 at a synthetic case's spots and in rings around them.

    ~/.venvs/peers/bin/python scripts/spot_rings.py CASE_NAME RESULT.exr

For each kind of spot in case.json (leak = A's moles on B, bmole, aspec, bspec) prints
the mean ΔE00 inside the spots (as shared/tools/evaluate.py scores them) and in rings of
1.5–3 spot radii around them (on B's face). A spot score near its ring's is the
transfer's local error, not the spot's own problem (a leaked mole, a highlight).
Needs the shared scorer beside the repository (../shared/tools or /work/shared/tools).
"""
import os
import sys
import numpy as np

from shared_tools import shared  # puts shared/tools on sys.path
import colour
import facelib as fl
from evaluate import to_lab

name, res = sys.argv[1], sys.argv[2]
case_dir = os.path.join(shared, "data", "synthetic", name)
case = fl.load_json(case_dir + "/case.json")
truth = fl.read_exr(case_dir + "/truth.exr")
result = fl.read_image_linear(res)
face = fl.region_masks(truth.shape, fl.read_pts(case_dir + "/B.pts"))["face"] > 0
white = 4.0 * np.median(fl.luminance(truth)[face])  # as evaluate.py
de = colour.delta_E(to_lab(result, white), to_lab(truth, white), method="CIE 2000")
r0 = case.get("mole_radius_b", 3.0)
out = []
for kind, key in [("leak", "a_moles"), ("bmole", "b_moles"), ("aspec", "a_spec"), ("bspec", "b_spec")]:
    spots = case.get(key) or []
    if not spots:
        continue
    inside = np.zeros(truth.shape[:2], bool)
    ring = np.zeros_like(inside)
    for s in spots:
        r = s[2] if len(s) > 2 else r0
        inside |= fl.disk(truth.shape, s[0], s[1], r) > 0
        ring |= (fl.disk(truth.shape, s[0], s[1], 3 * r) > 0) & ~(fl.disk(truth.shape, s[0], s[1], 1.5 * r) > 0)
    out.append("%s %.3f (ring %.3f)" % (kind, de[inside & face].mean(), de[ring & face].mean()))
print(name, "; ".join(out))
