"""Train a SoftJet-v0 controller: ``python train/train.py --config train/configs/ppo_cruise.yaml``.

Same options as ``softjet train`` (see docs/TRAINING.md).
"""

from __future__ import annotations

import sys

if __name__ == "__main__":
    from softjet_env.cli import main

    sys.exit(main(["train", *sys.argv[1:]]))
