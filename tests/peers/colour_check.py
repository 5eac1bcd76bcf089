"""Driver of tests/peers_colour.rs: runs the peer ../shared/peers/colour.py (its own
functions: colour-science with Bradford, and PyOpenColorIO 2.6 with the built-in config
ocio://cg-config-latest) on the values the Rust test wrote, and OCIO's ACES spaces.

usage: colour_check.py PEERS_DIR IN.npy OUT_DIR
Writes OUT_DIR/{cs,ocio,ocio_default}_{src}_{dst}.npy for the six pairs of srgb, lin709
and acescg (cs = colour-science, ocio = OPTIMIZATION_NONE, ocio_default = the default CPU
processor), OUT_DIR/aces_{fwd,inv}.npy (ACEScg -> ACES2065-1 and back, NONE), and prints
one JSON line: versions, config name, colour spaces used and the ACEScg -> ACES2065-1
matrix OCIO applies (product of its matrix ops, float64).
"""
import importlib.util
import json
import os
import sys

import numpy as np

peers, inp, out = sys.argv[1:4]
sys.path.insert(0, peers)  # colour.py imports peerio, then drops its folder itself
spec = importlib.util.spec_from_file_location("peers_colour", os.path.join(peers, "colour.py"))
peer = importlib.util.module_from_spec(spec)
spec.loader.exec_module(peer)
import colour  # noqa: E402  (colour-science, once colour.py has cleaned sys.path)
import PyOpenColorIO as ocio  # noqa: E402

CONFIG = "ocio://cg-config-latest"
img = np.ascontiguousarray(np.load(inp)[..., :3], np.float32)
info = {"colour_science": colour.__version__, "ocio": ocio.__version__, "pairs": {}}
for src in ("srgb", "lin709", "acescg"):
    for dst in ("srgb", "lin709", "acescg"):
        if src == dst:
            continue
        y, _ = peer.convert_colour(img, src, dst, "Bradford")
        np.save(os.path.join(out, f"cs_{src}_{dst}.npy"), y)
        for label, opt in (("ocio", ocio.OPTIMIZATION_NONE), ("ocio_default", None)):
            cpu, name, spaces = peer.ocio_processor(CONFIG, src, dst, opt)
            z = img.copy()
            cpu.applyRGB(z)
            np.save(os.path.join(out, f"{label}_{src}_{dst}.npy"), z)
        info["config"] = name
        info["pairs"][f"{src}->{dst}"] = spaces

cfg = ocio.Config.CreateFromFile(CONFIG)
names = [cfg.getColorSpace(n).getName() for n in ("ACEScg", "ACES2065-1")]
info["aces_spaces"] = names
for label, (s, d) in (("fwd", names), ("inv", names[::-1])):
    proc = cfg.getProcessor(s, d).getOptimizedProcessor(ocio.OPTIMIZATION_NONE)
    z = img.copy()
    proc.getDefaultCPUProcessor().applyRGB(z)
    np.save(os.path.join(out, f"aces_{label}.npy"), z)
    if label == "fwd":
        m = np.eye(4)
        ops = []
        for t in proc.createGroupTransform():
            ops.append(type(t).__name__)
            if isinstance(t, ocio.MatrixTransform):
                mt = np.array(t.getMatrix(), np.float64).reshape(4, 4)
                if t.getDirection() == ocio.TRANSFORM_DIR_INVERSE:
                    mt = np.linalg.inv(mt)
                m = mt @ m
        info["aces_ops"] = ops
        info["aces_matrix"] = m[:3, :3].tolist()
print(json.dumps(info))
