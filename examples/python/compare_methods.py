"""Three strategies at equal time: error against time, and the images side by side.

    make python
    target/python-venv/bin/python examples/python/compare_methods.py [SCENE] [OUT.png]

Renders SCENE (default scenes/studio.glb) with the BSDF, environment-map and MIS strategies for the same
budgets of seconds, measures each image's relative MSE against a 1024-spp reference with
embrace.compare (the command line's own measurement), plots error against time, and shows the
images of the largest budget beside the reference. Writes OUT.png (default docs/python/compare_methods.png).
"""

import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import embrace  # noqa: E402

scene = sys.argv[1] if len(sys.argv) > 1 else "scenes/studio.glb"
out = sys.argv[2] if len(sys.argv) > 2 else "docs/python/compare_methods.png"
size = dict(width=160, height=120)
methods = ["bsdf/sobol", "env/sobol", "mis/sobol"]
times = [0.05, 0.1, 0.2, 0.4]

rows = embrace.compare(scene, methods=methods, times=times, seeds=2, reference_spp=1024, **size)
reference = embrace.render(scene, spp=1024, **size).image
images = {m: embrace.render(scene, strategy=m.split("/")[0], time=times[-1], **size).image for m in methods}


def show(img):
    """The linear image through a simple display curve, for the figure only."""
    return np.clip(img / (1 + img), 0, 1) ** (1 / 2.2)


fig = plt.figure(figsize=(12, 6.4), constrained_layout=True)
grid = fig.add_gridspec(2, 4)
ax = fig.add_subplot(grid[0, :2])
for m in methods:
    mine = [r for r in rows if r["method"] == m]
    budgets = sorted({r["budget"] for r in mine})
    secs = [np.mean([r["seconds"] for r in mine if r["budget"] == b]) for b in budgets]
    err = [np.mean([r["rel_mse"] for r in mine if r["budget"] == b]) for b in budgets]
    ax.loglog(secs, err, "o-", label=m)
ax.set_xlabel("render seconds")
ax.set_ylabel("relative MSE (mean of 2 seeds)")
ax.set_title(f"{os.path.basename(scene)}, {size['width']}×{size['height']}: error against time")
ax.grid(True, which="both", alpha=0.3)
ax.legend()
panels = [("reference, 1024 spp", reference)] + [(f"{m}, {times[-1]} s", images[m]) for m in methods]
for i, (title, img) in enumerate(panels):
    a = fig.add_subplot(grid[1, i])
    a.imshow(show(img))
    a.set_title(title, fontsize=10)
    a.axis("off")
os.makedirs(os.path.dirname(out) or ".", exist_ok=True)
fig.savefig(out, dpi=80)
print(f"wrote {out}")
