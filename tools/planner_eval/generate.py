"""Write the planner evaluation set to JSON Lines (one command per line).

    python tools/planner_eval/generate.py --n 320 --seed 0 --out out/planner_eval.jsonl

The same generator (nmm_hri.bench.planner.generate_eval_set) feeds `nmm-hri bench planner`;
this file only exports it for inspection or for other tools. Each line: id, split ("tune" or
"heldout"), category, the script (fragments and the object pointed at while each is said),
the scene, and the gold intention (null: nothing may move) with its compiled program.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from nmm_hri.bench.planner import generate_eval_set, gold_program
from nmm_hri.session.synth import scene_object_json


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=320)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("out/planner_eval.jsonl"))
    args = parser.parse_args()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with args.out.open("w", encoding="utf-8") as f:
        for item in generate_eval_set(args.n, args.seed):
            program = gold_program(item)
            f.write(json.dumps({
                "id": item.id, "split": item.split, "category": item.category,
                "say": item.text, "script": [list(s) for s in item.script],
                "scene": [scene_object_json(o) for o in item.scene.objects],
                "holding": item.scene.holding,
                "gold": None if item.gold is None else [
                    {"action": s.action, "object": s.object_id, "params": dict(s.params)}
                    for s in item.gold],
                "gold_program": None if program is None else [c.as_dict() for c in program.steps],
            }) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
