# Run by roundtrip.sh inside YADE (yade -n -x): reads triax's textExt, prints
# what it read, writes it back with YADE's own exporter.
import sys

from yade import export, ymport

O.bodies.append(ymport.textExt("yade/packing.txt", format="x_y_z_r"))
print("YADE read %d spheres; sum r = %.12g m; sum z = %.12g m" % (
    len(O.bodies), sum(b.shape.radius for b in O.bodies),
    sum(b.state.pos[2] for b in O.bodies)))
export.textExt("yade/from_yade.txt", format="x_y_z_r")
sys.exit(0)
