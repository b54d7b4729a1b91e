"""Write in.sample and run it with LIGGGHTS (Debian package ``liggghts``, 3.8):
``cd tests/data/liggghts && python make_liggghts_sample.py``. 16 disks (type 1) settle under
gravity in a box of frozen wall particles (type 2); the last 500 steps are dumped twice with
the LIGGGHTS lines of docs/import.md (``compute pair/gran/local id force_normal
force_tangential``), giving atoms.dump and contacts.dump."""

import random
import subprocess

random.seed(2)
d = 0.01  # wall particles' diameter [m]
head = """\
atom_style granular
atom_modify map array
dimension 2
boundary f f p
newton off
communicate single vel yes
units si
region box block -0.01 0.07 -0.01 0.07 -0.0005 0.0005 units box
create_box 2 box
neighbor 0.001 bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype 5.e6 5.e6
fix m2 all property/global poissonsRatio peratomtype 0.45 0.45
fix m3 all property/global coefficientRestitution peratomtypepair 2 0.5 0.5 0.5 0.5
fix m4 all property/global coefficientFriction peratomtypepair 2 0.5 0.5 0.5 0.5
fix m5 all property/global characteristicVelocity scalar 1.0
pair_style gran model hooke tangential history
pair_coeff * *
timestep 0.00001
"""
lines = []
for k in range(7):  # walls: rows of touching particles, centres on x, y = 0 and 0.06
    for x, y in ((0.0, k * d), (0.06, k * d)) + (((k * d, 0.0), (k * d, 0.06)) if 0 < k < 6
                                                 else ()):
        lines.append(f"create_atoms 2 single {x!r} {y!r} 0 units box")
for k in range(16):
    x = 0.012 + (k % 4) * 0.012 + 0.001 * random.random()
    y = 0.012 + (k // 4) * 0.011
    lines.append(f"create_atoms 1 single {x!r} {y!r} 0 units box")
tail = """\
group wall type 2
group bulk type 1
neigh_modify exclude type 2 2
set group wall diameter 0.01 density 2500
set group bulk diameter 0.0105 density 2500
fix frozen wall freeze
fix grav bulk gravity 9.81 vector 0 -1 0
fix integr bulk nve/sphere
fix e2d all enforce2d
compute gran all pair/gran/local id force_normal force_tangential
run 20000
dump contacts all local 500 contacts.dump c_gran[1] c_gran[2] c_gran[3] c_gran[4] &
  c_gran[5] c_gran[6] c_gran[7] c_gran[8] c_gran[9]
dump_modify contacts format "%g %g %g %.17g %.17g %.17g %.17g %.17g %.17g"
dump atoms all custom 500 atoms.dump id type x y z radius vx vy omegaz
dump_modify atoms format "%d %d %.17g %.17g %.17g %.17g %.17g %.17g %.17g"
run 500
"""
with open("in.sample", "w") as fh:
    fh.write("# made by make_liggghts_sample.py\n" + head + "\n".join(lines) + "\n" + tail)
subprocess.run(["liggghts", "-in", "in.sample", "-log", "none", "-echo", "none"], check=True,
               stdout=subprocess.DEVNULL)
