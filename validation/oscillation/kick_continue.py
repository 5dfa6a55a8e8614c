"""Continue a finished (or wall-clock-stopped) run from its last checkpoint with a one-off lateral tip kick.

Copies SRC to DST (the source run is left as it was), then resumes DST with the kick and a longer
distance stop (both outside the physics before the kick; the config hash differs only by the kick).

  python validation/oscillation/kick_continue.py SRC DST --kick-dt 5 --amplitude 0.05 --extra-distance 2.5
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from dynfrac import Simulation, load_config

p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
p.add_argument("src", type=Path)
p.add_argument("dst", type=Path)
p.add_argument("--kick-dt", type=float, default=5.0, help="kick this long (ξ/c_s) after the checkpoint")
p.add_argument("--amplitude", type=float, default=0.05, help="kick amplitude (c_s)")
p.add_argument("--radius", type=float, default=2.0, help="kick radius (ξ)")
p.add_argument("--extra-distance", type=float, default=2.5, help="further travel, in H")
p.add_argument("--wall", type=float, default=3600.0, help="wall-clock limit (s)")
p.add_argument("--set", action="append", default=[], help="further overrides")
p.add_argument("--no-kick", action="store_true", help="just continue (e.g. with --set run.stop_after_split=80)")
a = p.parse_args()

s = json.loads((a.src / "summary.json").read_text())
t_end, d_end = float(s["t"]), float(s["d_over_H"])
shutil.copytree(a.src, a.dst)
kick = [] if a.no_kick else [f"setup.kick_time={t_end + a.kick_dt}", f"setup.kick_amplitude={a.amplitude}",
                             f"setup.kick_radius={a.radius}"]
over = kick + [f"run.max_distance={d_end + a.extra_distance}",
        f"run.wall_clock_limit={a.wall}", "run.threads=1", "run.progress=false"] + a.set
cfg = load_config(a.dst / "config.toml", over)
print(f"resuming {a.dst} at t = {t_end:.1f}, d/H = {d_end:.2f}"
      + ("" if a.no_kick else f"; kick at t = {t_end + a.kick_dt:.1f}"), flush=True)
summary = Simulation(cfg, a.dst, resume=True, force=True).run()
print(json.dumps({k: summary.get(k) for k in ("status", "reason", "t", "d_over_H", "v", "y_tip")}), flush=True)
sys.exit(0)
