"""One-off rewrite of the shipped policy zips (issue 23, bugs 1 and 2); run once, kept as the record.

1. The PPO zips pickled their learning-rate schedule as a project class (``softjet_env.training.
   LinearSchedule``, later ``softjet_env.rl.training.LinearSchedule``), so plain
   ``PPO.load(path)`` failed wherever that module path does not exist. Each such schedule
   (``learning_rate``, and the ``lr_schedule``, ``clip_range``, ``clip_range_vf`` that wrap it) is
   replaced by SB3's own classes with the same values: ``LinearSchedule(v, 0.0, 1.0)``
   (v * progress_remaining, what the project class computed) inside ``FloatSchedule``.
2. The policy's VecNormalize statistics, read from the sibling ``<stem>_vecnormalize.pkl``, are
   added as the plain-JSON member ``softjet_vecnormalize.json``
   (:data:`softjet_env.rl.policies.VECNORMALIZE_MEMBER`), so a zip copied alone still normalizes;
   and the part of the sibling ``<stem>_run_info.json`` a policy needs (environment, options,
   hyper-parameters: :func:`softjet_env.rl.policies.run_info_to_embed`) as
   ``softjet_run_info.json``, so that it also knows its task.

Every other member (the network and optimizer parameters) is copied byte for byte, so the pinned
returns do not move. Usage, from the checkout::

    PYTHONPATH=$PWD python train/rewrite_shipped_zips.py [ZIP ...]   # default: assets/policies/*.zip

Running it again changes nothing (it reports "unchanged").
"""

from __future__ import annotations

import base64
import io
import json
import pickle
import sys
import zipfile
from pathlib import Path

from stable_baselines3.common.save_util import data_to_json
from stable_baselines3.common.utils import FloatSchedule, LinearSchedule

from softjet_env.atomic_files import atomic_write
from softjet_env.rl.policies import (
    RUN_INFO_MEMBER,
    VECNORMALIZE_MEMBER,
    run_info_path_for,
    run_info_to_embed,
    vecnormalize_path_for,
    vecnormalize_stats,
)

ROOT = Path(__file__).resolve().parents[1]
SCHEDULE_KEYS = ("learning_rate", "lr_schedule", "clip_range", "clip_range_vf")


class _OldLinearSchedule:
    """Stands in for the project's former LinearSchedule while unpickling (its state: initial_value)."""

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.initial_value


class _Unpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str):
        if module.startswith("softjet_env") and name == "LinearSchedule":
            return _OldLinearSchedule
        if module.startswith("softjet_env"):
            raise ValueError(f"unexpected project object {module}.{name} in a schedule")
        return super().find_class(module, name)


def _to_sb3(obj):
    """The same schedule with the project class replaced by SB3's."""
    if isinstance(obj, _OldLinearSchedule):
        return LinearSchedule(float(obj.initial_value), 0.0, 1.0)
    if isinstance(obj, FloatSchedule):
        return FloatSchedule(_to_sb3(obj.value_schedule))
    return obj


def rewrite(zip_path: Path) -> str:
    with zipfile.ZipFile(zip_path) as zf:
        infos = zf.infolist()
        members = {i.filename: zf.read(i.filename) for i in infos}
    data = json.loads(members["data"])
    changed = {}
    for key in SCHEDULE_KEYS:
        item = data.get(key)
        if isinstance(item, dict) and ":serialized:" in item:
            raw = base64.b64decode(item[":serialized:"])
            if b"softjet_env" in raw:
                changed[key] = _to_sb3(_Unpickler(io.BytesIO(raw)).load())
    if changed:
        data.update(json.loads(data_to_json(changed)))
        members["data"] = json.dumps(data, indent=4).encode()
    new_stats = None
    vn = vecnormalize_path_for(zip_path)
    if vn is not None and VECNORMALIZE_MEMBER not in members:
        with open(vn, "rb") as f:
            new_stats = vecnormalize_stats(pickle.load(f))
    new_info = None
    info_file = run_info_path_for(zip_path)
    if info_file is not None and RUN_INFO_MEMBER not in members:
        new_info = run_info_to_embed(json.loads(info_file.read_text(encoding="utf-8")))
    if not changed and new_stats is None and new_info is None:
        return "unchanged"

    def write(tmp: Path) -> None:
        with zipfile.ZipFile(tmp, "w") as out:
            for info in infos:
                out.writestr(info, members[info.filename])
            for member, body in ((VECNORMALIZE_MEMBER, new_stats), (RUN_INFO_MEMBER, new_info)):
                if body is not None:
                    out.writestr(member, json.dumps(body, allow_nan=False), compress_type=zipfile.ZIP_DEFLATED)

    atomic_write(zip_path, write)
    what = [f"schedules {', '.join(changed)} -> SB3 classes"] if changed else []
    if new_stats is not None:
        what.append(f"embedded {vn.name} as {VECNORMALIZE_MEMBER}")
    if new_info is not None:
        what.append(f"embedded {info_file.name} ({', '.join(new_info)}) as {RUN_INFO_MEMBER}")
    return "; ".join(what)


def main(argv: list[str]) -> int:
    paths = [Path(a) for a in argv] or sorted((ROOT / "assets" / "policies").glob("*.zip"))
    for p in paths:
        print(f"{p.name}: {rewrite(p)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
