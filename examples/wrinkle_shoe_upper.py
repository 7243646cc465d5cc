"""Parametric wrinkles on the shoe upper's top line (the paper's Fig. 9: n=10, e=10, a=2).

Runs unmodified in CQ-editor (``show_object`` shows the result as its parts: the untouched
faces, the wrinkled patch, the top line C) and as plain Python (``python
examples/wrinkle_shoe_upper.py`` prints the figures and writes upper_wrinkled.step beside this
file).
"""

from pathlib import Path

import cadquery as cq

import wrinkle_cq as wq

if "show_object" not in globals():  # plain Python: write the result instead of showing it

    def show_object(obj, name=None, options=None):
        wq.write_step(obj.shape, Path(__file__).with_name(f"{name or 'result'}.step"))


HERE = Path(__file__).resolve().parent
upper = wq.read_step(HERE.parent / "fixtures" / "step" / "shoe_upper.step")  # a CadQuery shape

result = (
    cq.Workplane()
    .add(upper)
    .freeBoundary(">Z")  # the top line: the higher of the upper's two free chains (no edge indices)
    .wrinkle(amplitude=2.0, extent=10.0, count=10)
)
print(result.result)  # the Workplane carries the WrinkleResult (and its report, as --report writes it)
show_object(result.result, name="upper_wrinkled")
