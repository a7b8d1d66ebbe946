"""The MJCF the simulator writes of its worlds (`dexfly mjcf`, what `dexfly bench sim --against
mujoco` times) loads in MuJoCo with the same joints, actuators and free bodies, and is physically
the same scene: held at its start joint positions for one second, the arms stay put and the
object stays resting on the table instead of falling through it or flying off.

The binary comes from DEXFLY_BIN; mujoco is installed by scripts/setup.sh."""

import json
import os
import subprocess

import mujoco
import numpy as np
import pytest

TASKS = ["grasp", "pour", "lift", "handover"]


def write_mjcf(task, out):
    binary = os.environ.get("DEXFLY_BIN")
    if not binary:
        pytest.skip("DEXFLY_BIN not set (scripts/test.sh sets it)")
    proc = subprocess.run([binary, "mjcf", "--task", task, "--out", str(out), "--json"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("task", TASKS)
def test_the_world_as_mjcf_loads_and_rests_in_mujoco(task, tmp_path):
    xml = tmp_path / f"{task}.xml"
    fig = write_mjcf(task, xml)
    m = mujoco.MjModel.from_xml_path(str(xml))
    d = mujoco.MjData(m)
    hinges, free = fig["hinges"], fig["free_bodies"]
    assert hinges == 19 * (2 if task in ("lift", "handover") else 1)
    assert (m.nu, m.njnt, m.nq) == (hinges, hinges + free, hinges + 7 * free)
    assert m.ngeom == fig["geoms"]
    assert [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, k) for k in range(m.nu)] == fig["actuators"]
    mujoco.mj_resetDataKeyframe(m, d, 0)
    np.testing.assert_allclose(d.qpos, fig["qpos0"], atol=1e-6)
    q0 = d.qpos[:hinges].copy()
    obj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "cup" if task == "pour" else "object")
    mujoco.mj_forward(m, d)
    start = d.xpos[obj].copy()
    d.ctrl[:] = q0
    for _ in range(int(round(1.0 / m.opt.timestep))):
        mujoco.mj_step(m, d)
    assert np.all(np.isfinite(d.qpos))
    # The arms hold their targets (the arm joints within 0.05 rad; fingers are weak springs).
    arm = [k for k, n in enumerate(fig["actuators"]) if ".link" in n]
    assert len(arm) == 7 * hinges // 19
    assert np.max(np.abs(d.qpos[arm] - q0[arm])) < 0.05, d.qpos[arm] - q0[arm]
    # The object rests where it was: within 1 cm, not through the table, not thrown.
    moved = np.linalg.norm(d.xpos[obj] - start)
    assert moved < 0.01, f"{task}: the object moved {moved:.3f} m at rest"
