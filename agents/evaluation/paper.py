"""The paper's reported numbers (Sec. IV-V of paper.tex), for the report and the figures."""

from __future__ import annotations

PAPER: dict[str, dict] = {
    # "A Hamming similarity of approximately 0.8 is achieved across all feet contacts."
    "gait_tracking": {"hamming": 0.8},
    # Noise table: scale -> (velocity RMSE m/s, Hamming similarity).
    "noise": {1.0: (0.10, 0.88), 5.0: (0.16, 0.86), 10.0: (0.12, 0.83), 25.0: (0.37, 0.69)},
    # "Without perturbations, the learned policy can achieve 100% success across all terrains."
    "transitions": {"platforms": 1.0, "hurdles": 1.0, "heightfield": 1.0, "stairs": 1.0},
    # "With perturbation, it achieved 85%, 100%, 90% completion rate" (platforms, hurdles, ...).
    "robustness": {"platforms": 0.85, "hurdles": 1.0, "heightfield": 0.90},
    # Perception figure: crosses a 9 cm platform with the heightmap, fails without it.
    "perception_ablation": {"perception": 1.0, "blind": 0.0},
    # Conclusion (2.0 Hz / 0.6 m/s): steps and hurdles up to 11 cm, stairs 9, heightfield 8.
    "terrain_limits": {"platforms": 0.11, "hurdles": 0.11, "stairs": 0.09, "heightfield": 0.08},
}
"""Experiment -> the paper's value(s); velocity tracking is only qualitative (VELOCITY_CLAIM)."""

VELOCITY_CLAIM = ("1.5 Hz cannot catch up with 0.8-1.0 m/s; 2.0-3.0 Hz can, and the higher "
                  "the frequency the better 1.0 m/s is followed")
