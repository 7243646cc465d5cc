"""A Rhino .3dm in, wrinkles on it, a Rhino .3dm out (Fig. 9's wrinkles on the shoe upper).

The upper is first written as ``shoe_upper.3dm`` beside this file (as a designer's Rhino file
would hold it: one named object), then read back like any .3dm, wrinkled along its top line,
and the whole wrinkled upper -- the wrinkle patch spliced into the trimmed upper, one Rhino
polysurface with its faces joined -- is written to ``upper_wrinkled.3dm``. Runs unmodified in
CQ-editor (``show_object`` shows the result) and as plain Python.
"""

from pathlib import Path

import cadquery as cq

import wrinkle_cq as wq
from wrinkle_cq.io.rhino import write_3dm

if "show_object" not in globals():  # plain Python: write the result instead of showing it

    def show_object(obj, name=None, options=None):
        wq.write_step(obj, HERE / f"{name or 'result'}.step")


HERE = Path(__file__).resolve().parent
last_3dm = HERE / "shoe_upper.3dm"
write_3dm(wq.read_step(HERE.parent / "fixtures" / "step" / "shoe_upper.step"), last_3dm)

upper = wq.read_3dm(last_3dm)  # a CadQuery shape, in mm from the file's unit
top_line = cq.Workplane().add(upper).freeBoundary(">Z")
wrinkled = top_line.wrinkle(amplitude=2.0, extent=10.0, count=10)  # the whole upper, wrinkle spliced in
write_3dm(wrinkled.val(), HERE / "upper_wrinkled.3dm", last_3dm)  # back to Rhino: trimmed faces and all
print(
    f"fit {wrinkled.report['fit']['max_deviation']:.2e} mm; {len(wq.faces_of(wrinkled.val()))} faces "
    f"written to upper_wrinkled.3dm"
)
show_object(wrinkled.val(), name="upper_from_rhino_wrinkled")
