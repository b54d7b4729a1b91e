# forcetopo's YADE export (docs/import.md): run inside YADE, e.g. exec(open(...).read()),
# with WALLS = the body ids of the left, right, bottom and top walls; 2D runs in the x-y plane.
walls = {w: -k for k, w in enumerate(WALLS, 1)}
with open("particles.csv", "w") as f:
    f.write("id,x,y,r,vx,vy,omega\n")
    for b in O.bodies:
        if isinstance(b.shape, Sphere):
            p, v, w = b.state.pos, b.state.vel, b.state.angVel
            f.write(f"{b.id},{p[0]!r},{p[1]!r},{b.shape.radius!r},{v[0]!r},{v[1]!r},{w[2]!r}\n")
with open("contacts.csv", "w") as f:
    f.write("i,j,fn,ft\n")
    for i in O.interactions:
        a, b = (i.id2, i.id1) if i.id1 in walls else (i.id1, i.id2)
        f.write(f"{a},{walls.get(b, b)},{i.phys.normalForce.norm()!r},{i.phys.shearForce.norm()!r}\n")
