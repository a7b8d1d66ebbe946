"""MuJoCo's half of `dexfly bench sim --against mujoco` (run by the CLI, not by hand).

Reads the job the bench wrote (argv[1]: JSON with the MJCF path, the joint targets per control
step and the physics steps per control step), loads the scene the bench wrote from the rapier
world, drives its position actuators with the same targets, and times mj_step: one untimed pass
that counts contacts and where the object ends, then `passes` timed passes, best kept. Prints
one JSON object on stdout. Exit status 3 when the mujoco package is missing.
"""
import json
import sys
import time

try:
    import mujoco
    import numpy as np
except ImportError as e:  # the CLI turns this into a clear error
    print(json.dumps({"error": f"{e.name} is not installed in {sys.executable}"}))
    sys.exit(3)

job = json.load(open(sys.argv[1]))
model = mujoco.MjModel.from_xml_path(job["xml"])
data = mujoco.MjData(model)
key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "start")
ctrl = np.asarray(job["ctrl"], dtype=np.float64)
per_control = int(job["physics_per_control"])
obj = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, job["object_body"])


def run(count):
    mujoco.mj_resetDataKeyframe(model, data, key)
    contacts = 0
    t0 = time.perf_counter()
    for c in ctrl:
        data.ctrl[:] = c
        for _ in range(per_control):
            mujoco.mj_step(model, data)
        if count:
            contacts += data.ncon
    return time.perf_counter() - t0, contacts


_, contacts = run(True)
object_z = float(data.xpos[obj][2]) if obj >= 0 else None
best = min(run(False)[0] for _ in range(int(job["passes"])))
steps = len(ctrl) * per_control
print(json.dumps({
    "mujoco_version": mujoco.__version__,
    "physics_steps": steps,
    "seconds": best,
    "steps_per_s": steps / best,
    "contacts_per_control_step": contacts / max(1, len(ctrl)),
    "object_final_z": object_z,
    "nq": int(model.nq), "nv": int(model.nv), "nu": int(model.nu), "njnt": int(model.njnt),
    "nbody": int(model.nbody), "ngeom": int(model.ngeom),
    "timestep": float(model.opt.timestep),
    "solver": int(model.opt.solver), "iterations": int(model.opt.iterations),
}))
