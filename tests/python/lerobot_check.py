"""Reads a LeRobot dataset folder with whichever `lerobot` this interpreter has and prints what
it read as one JSON line, so one test can check an export against several lerobot releases,
each in its own venv (the current release needs Python >= 3.12 and its own torch; scripts/setup.sh).

    python lerobot_check.py ROOT [EPISODE:FRAME ...]
"""

import importlib.metadata
import json
import sys

from lerobot.datasets.lerobot_dataset import LeRobotDataset


def main(root, probes):
    ds = LeRobotDataset("dexfly/export-check", root=root)
    out = {
        "lerobot": importlib.metadata.version("lerobot"),
        "python": sys.version.split()[0],
        "episodes": ds.num_episodes,
        "frames": ds.num_frames,
        "len": len(ds),
        "fps": ds.fps,
        "robot_type": ds.meta.robot_type,
        "state_names": ds.features["observation.state"]["names"],
        "action_names": ds.features["action"]["names"],
        "items": [],
    }
    for probe in probes:
        ep, k = (int(x) for x in probe.split(":"))
        start = int(ds.meta.episodes[ep]["dataset_from_index"])
        item = ds[start + k]
        out["items"].append({
            "episode": ep, "frame": k, "start": start,
            "episode_index": int(item["episode_index"]), "frame_index": int(item["frame_index"]),
            "timestamp": float(item["timestamp"]),
            "state": item["observation.state"].tolist(), "action": item["action"].tolist(),
        })
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
