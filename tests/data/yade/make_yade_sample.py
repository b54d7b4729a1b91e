# Make tests/data/yade/particles.csv and contacts.csv with YADE (Debian package yade):
#   cd tests/data/yade && yade -n -x make_yade_sample.py
# 30 disks (spheres kept in the x-y plane) settle under gravity in a box of four walls; then
# export_forcetopo.py, the export script of docs/import.md, writes the two tables.
import random

random.seed(1)
O.materials.append(FrictMat(young=1e6, poisson=0.3, frictionAngle=0.5, density=2600))
side = 6.0
WALLS = [O.bodies.append(utils.wall(pos, axis=ax)) for pos, ax in
         ((0.0, 0), (side, 0), (0.0, 1), (side, 1))]
for k in range(30):
    x, y = 0.5 + (k % 6) * 1.0, 0.5 + (k // 6) * 1.05
    r = 0.5 * (1.0 + 0.2 * (random.random() - 0.5))
    b = O.bodies.append(utils.sphere((x + 0.02 * random.random(), y, 0.0), r))
    O.bodies[b].state.blockedDOFs = "zXY"
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()]),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()],
                    [Ip2_FrictMat_FrictMat_FrictPhys()], [Law2_ScGeom_FrictPhys_CundallStrack()]),
    NewtonIntegrator(gravity=(0, -9.81, 0), damping=0.4),
]
O.dt = 0.5 * PWaveTimeStep()
O.run(20000, True)
exec(open("export_forcetopo.py").read())
