"""Where the shared scorer is, for the scripts beside this file that read the synthetic cases.

    from shared_tools import shared  # also puts shared/tools on sys.path (facelib, evaluate)

`shared` is the folder holding tools/ and data/: ../shared beside the repository, else
/work/shared.
"""
import os
import sys

_here = os.path.dirname(os.path.abspath(__file__))
for _d in (os.path.join(_here, "..", "..", "shared"), "/work/shared"):
    if os.path.isdir(os.path.join(_d, "tools")):
        shared = _d
        break
else:
    raise SystemExit("no shared/tools found beside the repository (../shared or /work/shared)")
sys.path.insert(0, os.path.join(shared, "tools"))
