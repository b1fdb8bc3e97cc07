# YADE side of scripts/bench-vs-yade.sh: a planar triangular lattice of equal spheres (rows
# horizontal, radius R, spacing 2R), every neighbour pair bonded (CohFrictMat with unbreakable
# cohesion), motion locked to the plane, local damping 0.7. Prints one JSON line.
import json, os, time, random
N_TARGET = int(os.environ.get("LATTICE_PARTICLES", "10000"))
STEPS = int(os.environ.get("LATTICE_STEPS", "500"))
R = 1e-4
cols = int((N_TARGET * 2 / 3 ** 0.5) ** 0.5)
rows = max(1, N_TARGET // cols)
O.materials.append(CohFrictMat(young=60e9, poisson=0.25, density=2650, frictionAngle=0.5,
                               normalCohesion=1e100, shearCohesion=1e100,
                               momentRotationLaw=True, isCohesive=True, label='m'))
random.seed(1)
for j in range(rows):
    for i in range(cols):
        x = 2 * R * i + (R if j % 2 else 0.0)
        y = 3 ** 0.5 * R * j
        b = sphere((x, y, 0), R, material='m')
        b.state.blockedDOFs = 'zXY'
        b.state.vel = Vector3(random.uniform(-1e-3, 1e-3), random.uniform(-1e-3, 1e-3), 0)
        O.bodies.append(b)
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(aabbEnlargeFactor=1.01)]),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=1.01)],
                    [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True,
                                                             setCohesionOnNewContacts=False)],
                    [Law2_ScGeom6D_CohFrictPhys_CohesionMoment()]),
    NewtonIntegrator(damping=0.7),
]
O.dt = 0.5 * PWaveTimeStep()
O.run(50, True)
contacts = sum(1 for i in O.interactions if i.isReal)
t0 = time.time()
O.run(STEPS, True)
secs = time.time() - t0
print(json.dumps({"code": "yade", "particles": len(O.bodies), "contacts": contacts,
                  "steps": STEPS, "seconds": secs,
                  "contact_steps_per_second": contacts * STEPS / secs}))
