"""A Rhino .3dm in, wrinkles on it, a Rhino .3dm out (Fig. 9's wrinkles on the shoe upper).

The upper is first written as ``shoe_upper.3dm`` beside this file (as a designer's Rhino file
would hold it: one named object), then read back like any .3dm, wrinkled along its top line,
and the wrinkled patch is written to ``upper_wrinkle_patch.3dm`` (rhino3dm can write untrimmed
faces only: the patch, exact; the whole spliced upper goes to STEP). Runs unmodified in
CQ-editor (``show_object`` shows the result) and as plain Python.
"""

from pathlib import Path

import cadquery as cq

import wrinkle_cq as wq
from wrinkle_cq.rhino import write_3dm

if "show_object" not in globals():  # plain Python: write the result instead of showing it
    def show_object(obj, name=None, options=None):
        wq.write_step(obj, HERE / f"{name or 'result'}.step")

HERE = Path(__file__).resolve().parent
last_3dm = HERE / "shoe_upper.3dm"
write_3dm(wq.read_step(HERE.parent / "fixtures" / "step" / "shoe_upper.step"), last_3dm)

upper = wq.read_3dm(last_3dm)  # a CadQuery shape, in mm from the file's unit
top_line = cq.Workplane().add(upper).freeBoundary(">Z")
patch = top_line.wrinkle(amplitude=2.0, extent=10.0, count=10, patch_only=True)
write_3dm(patch.val(), HERE / "upper_wrinkle_patch.3dm", last_3dm)  # back to Rhino, exact
wrinkled = top_line.wrinkle(amplitude=2.0, extent=10.0, count=10)  # the whole upper (trimmed faces: STEP)
print(f"fit {wrinkled.report['fit']['max_deviation']:.2e} mm; patch written to upper_wrinkle_patch.3dm")
show_object(wrinkled.val(), name="upper_from_rhino_wrinkled")
