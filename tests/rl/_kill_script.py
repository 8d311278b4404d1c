"""Child process of test_kill.py: trains on the fake env, printing markers; may slow writes."""

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from fakes import fake_env_factory, tiny_model_factory  # noqa: E402

import drlth.checkpoint as ck  # noqa: E402
from drlth.config import load_dataclass  # noqa: E402
from drlth.rl.config import TrainConfig  # noqa: E402
from drlth.rl.trainer import Trainer  # noqa: E402

run_dir, mode = sys.argv[1], sys.argv[2]
cfg = load_dataclass(
    TrainConfig,
    {
        "num_envs": 2,
        "total_timesteps": 10**7,
        "ppo": {"n_steps": 32, "chunk_len": 16, "minibatch_size": 32, "n_epochs": 1},
        "checkpoint_every": 1,
        "model": {"name": "tiny"},
        "log": {"progress_bar": False, "tensorboard": False},
    },
)
if mode == "ckpt":
    orig = ck._write_file
    count = {"n": 0}

    def slow_write(path, data):
        count["n"] += 1
        if count["n"] > 4:  # from the second checkpoint on, stall in the middle of the write
            half = len(data) // 2
            with open(path, "wb") as f:
                f.write(data[:half])
                f.flush()
                print("WRITING", flush=True)
                time.sleep(60)
        orig(path, data)

    ck._write_file = slow_write

tr = Trainer.create(cfg, run_dir, env_factory=fake_env_factory, model_factory=tiny_model_factory)
while True:
    tr.train_update()
    tr.save()
    print(f"SAVED {tr.updates}", flush=True)
