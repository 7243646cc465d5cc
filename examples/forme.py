"""The forme of the bundled shoe last: its upper cut along the centre line into the inside and
the outside halves, each flattened, and the mean forme (paper patterns are drawn on it).

Runs unmodified in CQ-editor (``show_object`` shows the mean forme beside the two halves) and
as plain Python (writes ``forme.dxf`` and ``forme.png`` beside this file and prints the figures).
"""

from pathlib import Path

import cadquery as cq

import wrinkle_cq as wq

HERE = Path(__file__).resolve().parent
if "show_object" not in globals():  # plain Python: nothing to show, the files are the result

    def show_object(obj, name=None, options=None):
        pass


last = wq.read_step(HERE.parent / "fixtures" / "step" / "shoe_last.step")
upper = [1, 3]  # the last's side faces (wrinkle-cq inspect fixtures/step/shoe_last.step): its upper
fm = wq.forme(last, upper)
fm.dxf(HERE / "forme.dxf")
fm.image(HERE / "forme.png")
r = fm.report
for half in ("inside", "outside"):
    h = r[half]
    print(
        f"{half}: length error max {100 * h['length_error']['max']:.1f} % (plain ARAP "
        f"{100 * h['plain']['length_error']['max']:.1f} %), mean {100 * h['length_error']['mean']:.2f} %, "
        f"largest at the {h['largest_distortion']['region']}"
    )
print(
    f"mean forme {r['mean']['area']:.0f} mm2, within {max(r[k]['mean_distance']['max'] for k in ('inside', 'outside')):.1f} "  # noqa: E501
    f"mm of each half -> forme.dxf, forme.png"
)


def _wire(loop, dy=0.0):
    return cq.Wire.makePolygon([cq.Vector(float(x), float(y) + dy, 0.0) for x, y in loop], close=True)


show_object(_wire(fm.inside.outline[0]), name="inside", options={"color": "blue"})
show_object(_wire(fm.outside.outline[0], 150.0), name="outside", options={"color": "red"})
show_object(_wire(fm.mean, 300.0), name="mean forme", options={"color": "black"})
