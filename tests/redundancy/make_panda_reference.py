"""Regenerate tests/redundancy/panda_rtb_reference.json: the wrist centre of the Franka Panda by the Robotics
Toolbox for Python's own model (roboticstoolbox.models.DH.Panda): the origin of its frame 5, at random postures
of joints 1-4 within the toolbox's limits (joints 5-7 at random values too: the point does not depend on them);
and its tool centre point (``fkine`` with the model's tool, ``tcp``), which joints 1-6 place.

    python tests/redundancy/make_panda_reference.py        (needs `pip install roboticstoolbox-python`)
"""
import json
import os

import numpy as np

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "panda_rtb_reference.json")


def main() -> int:
    import roboticstoolbox as rtb
    robot = rtb.models.DH.Panda()
    lim = np.asarray(robot.qlim).T
    q = lim[:, 0] + (lim[:, 1] - lim[:, 0]) * np.random.default_rng(0).random((25, 7))
    p = np.array([robot.fkine_all(t)[5].t for t in q])
    tcp = np.array([robot.fkine(t).t for t in q])
    with open(OUT, "w") as f:
        json.dump({"toolbox": "roboticstoolbox-python", "toolbox_version": rtb.__version__, "model": "models.DH.Panda",
                   "point": "origin of frame 5 (fkine_all index 5)", "q": q.tolist(), "p": p.tolist(),
                   "tcp_point": "fkine(q) with the model's tool (0.103 m along z7)", "tcp": tcp.tolist(),
                   "qlim": lim.tolist()}, f, indent=1)
        f.write("\n")
    print(f"wrote {OUT} (roboticstoolbox-python {rtb.__version__})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
