"""Wrinkles where leather gathers, drawn as curves on the bundled shoe upper (no edge indices).

* **Flex wrinkles across the vamp**: where every shoe creases when the foot bends. C is the
  upper cut by the plane x = 200 mm (a vamp line from lasting margin to lasting margin, over
  two faces), wrinkled on both sides; its ends meet the margin obliquely, so they stop just
  short of it and the wrinkles fade out there (the report says by how much).
* **A loop around the upper** between the top line and the lasting margin (a slouch line):
  the plane through (140, 0, 37.2) tilted towards the heel; it crosses all four faces and is
  imprinted into them.

Runs unmodified in CQ-editor (``show_object`` shows both side by side, the loop 1.3 upper
widths along +y, each as its parts: the untouched faces, the wrinkled patch, C; untick one in
the object tree to hide it) and as plain Python (``python examples/upper_flex_wrinkles.py``
prints the figures and writes upper_vamp_flex.step and upper_loop.step beside this file, in
place). In ocp_vscode: ``show(vamp.result, loop.result)``.
"""

from pathlib import Path

import cadquery as cq

import wrinkle_cq as wq

if "show_object" not in globals():  # plain Python: write the results instead of showing them

    def show_object(obj, name=None, options=None):
        wq.write_step(obj.shape, Path(__file__).with_name(f"{name or 'result'}.step"))


HERE = Path(__file__).resolve().parent
upper = wq.read_step(HERE.parent / "fixtures" / "step" / "shoe_upper.step")

VAMP = wq.Section(point=(200.0, 0.0, 60.0), normal=(1.0, 0.0, 0.0))  # across the vamp
LOOP = wq.Section(point=(140.0, 0.0, 37.2), normal=(0.094, 0.0, 1.0))  # around the upper

vamp = cq.Workplane().add(upper).wrinkle(amplitude=2.0, extent=10.0, count=6, side="both", decay="smooth", curve=VAMP)
loop = (
    cq.Workplane()
    .add(upper)
    .wrinkle(amplitude=1.0, extent=5.0, count=24, curve=LOOP, amplitude_variation=0.25, spacing_variation=0.15, seed=3)
)
for name, wp in (("vamp flex", vamp), ("loop", loop)):  # noqa: B007
    cur = wp.report["boundary"]["curve"]
    print(wp.result)  # C, fit, area, in a few rounded lines
    print(
        f"  C is {'imprinted' if cur['imprinted'] else 'on the surface'}, pulled back "
        f"{cur['pulled_back'][0]:.2f}/{cur['pulled_back'][1]:.2f} mm; taper "
        + "/".join(f"{t:.1f}" for t in wp.report["parameters"]["taper"])
        + " mm"
    )
# both are whole uppers: side by side, not through each other
loop.result.loc = cq.Location((0.0, 1.3 * upper.BoundingBox().ylen, 0.0))
show_object(vamp.result, name="upper_vamp_flex")
show_object(loop.result, name="upper_loop")
