"""Peer for argus's controller: Stone Soup's sensor managers on the same decision, side by side.

`argus bench replay --export CASE.json` writes one decision problem of the replay's controller (3 virtual
PTZ cameras with 25 settings each, 3 tracked targets with their predicted covariances, 100 grid cells with
their existence probabilities; per camera and setting the visibility w and the information H^T R^-1 H of
every target it may see and the detection chance of every cell in its view) and argus's exact and greedy
choices with their times. This script sets the same scenario up in Stone Soup (PyPI `stonesoup`):

  - each camera is a Stone Soup `Sensor` with one `ActionableProperty`, its PTZ setting, whose
    `ActionGenerator` yields one `Action` per setting of the camera's grid;
  - the targets are Stone Soup `Track`s of `GaussianState`s carrying the predicted covariances;
  - the reward is argus's objective computed here with numpy, independently of argus: for each target the
    expected mutual information over which cameras detect (every subset, weighted by its probability, the
    detecting cameras' information matrices added: 0.5 ln det(I + P J)), plus eq. (10) for every cell with
    the detection chance 1 - prod(1 - p_d,c); the rewards of the cameras' settings not in a config are those
    of their current setting (Stone Soup's greedy manager scores one sensor at a time).

It runs `BruteForceSensorManager` (every joint setting) and `GreedySensorManager` (each camera on its own,
the others at their current setting), and reports the settings each chose, whether Stone Soup's brute force
equals argus's exact search (it must: same objective, exhaustive search; values within 1e-9), and the times
per decision with their ratio. Exits non-zero when the exact choices differ.

Usage: stonesoup_referee.py CASE.json [--json]
"""

import argparse
import datetime
import itertools
import json
import math
import sys
import time

import numpy as np
from stonesoup.base import Property
from stonesoup.sensor.sensor import Sensor
from stonesoup.sensormanager import BruteForceSensorManager, GreedySensorManager
from stonesoup.sensormanager.action import Action, ActionableProperty, ActionGenerator
from stonesoup.types.array import CovarianceMatrix, StateVector
from stonesoup.types.state import GaussianState
from stonesoup.types.track import Track


class SettingAction(Action):
    """Take setting `target_value` (an index into the camera's grid)."""

    def act(self, current_time, timestamp, init_value, **kwargs):
        return self.target_value


class SettingGenerator(ActionGenerator):
    """One action per setting of the camera's grid."""

    settings: int = Property(doc="Number of settings")

    @property
    def default_action(self):
        return SettingAction(generator=self, end_time=self.end_time, target_value=self.current_value)

    def __contains__(self, item):
        value = item.target_value if isinstance(item, SettingAction) else item
        return 0 <= value < self.settings

    def __iter__(self):
        for a in range(self.settings):
            yield SettingAction(generator=self, end_time=self.end_time, target_value=a)


class VirtualPtz(Sensor):
    """A virtual PTZ camera whose one actionable property is its setting."""

    index: int = Property(doc="The camera's index in the case")
    settings: int = Property(doc="Number of settings")
    setting: int = ActionableProperty(
        generator_cls=SettingGenerator, generator_kwargs_mapping={"settings": "settings"}, default=0
    )

    def measure(self, ground_truths, noise=True, **kwargs):
        return set()

    @property
    def measurement_model(self):
        return None


def binary_entropy(p):
    return sum(-x * math.log(x) for x in (p, 1.0 - p) if x > 0.0)


class ArgusObjective:
    """argus's objective f(S) of a joint setting, recomputed with numpy."""

    def __init__(self, case, cameras):
        self.case = case
        self.cameras = cameras

    def value(self, settings, tracks):
        case = self.case
        by_target = {}
        for c, a in enumerate(settings):
            for t in case["looks"][c][a]["targets"]:
                by_target.setdefault(t["target"], []).append((t["w"], np.array(t["information"])))
        total_targets = 0.0
        for track in tracks:
            i = track.metadata["index"]
            p = np.array(track.state.covar, dtype=float)
            sensors = by_target.get(i, [])
            expected = 0.0
            for pattern in itertools.product([False, True], repeat=len(sensors)):
                weight = 1.0
                j = np.zeros((4, 4))
                for detected, (w, info) in zip(pattern, sensors):
                    weight *= w if detected else 1.0 - w
                    if detected:
                        j = j + info
                if weight > 0.0:
                    sign, logdet = np.linalg.slogdet(np.eye(4) + p @ j)
                    expected += weight * 0.5 * logdet
            total_targets += expected
        miss = {}
        for c, a in enumerate(settings):
            for k, pd in case["looks"][c][a]["cells"]:
                miss[k] = miss.get(k, 1.0) * (1.0 - pd)
        total_cells = 0.0
        for k, m in miss.items():
            p = case["cells"][k]
            d = 1.0 - m
            total_cells += max(0.0, binary_entropy(p * d) - p * binary_entropy(d))
        return case["weight_targets"] * total_targets + case["weight_exploration"] * total_cells

    def __call__(self, config, tracks, metric_time, *args, **kwargs):
        settings = [cam.setting for cam in self.cameras]
        for sensor, actions in config.items():
            for action in actions:
                settings[sensor.index] = action.target_value
        return self.value(settings, tracks)


def run(case):
    start = datetime.datetime(2026, 1, 1)
    cameras = [VirtualPtz(index=c, settings=len(looks)) for c, looks in enumerate(case["looks"])]
    for cam in cameras:
        cam.timestamp = start
    tracks = set()
    for i, p in enumerate(case["targets"]):
        track = Track([GaussianState(StateVector([0.0] * 4), CovarianceMatrix(np.array(p)), timestamp=start)])
        track.metadata["index"] = i
        tracks.add(track)
    reward = ArgusObjective(case, cameras)
    when = start + datetime.timedelta(seconds=0.2)

    def chosen(config):
        settings = [cam.setting for cam in cameras]
        for sensor, actions in config.items():
            for action in actions:
                settings[sensor.index] = action.target_value
        return settings

    t0 = time.perf_counter()
    brute = BruteForceSensorManager(sensors=set(cameras), reward_function=reward)
    brute_config = brute.choose_actions(tracks, when)[0]
    brute_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    greedy = GreedySensorManager(sensors=set(cameras), reward_function=reward)
    greedy_config = greedy.choose_actions(tracks, when)[0]
    greedy_s = time.perf_counter() - t0
    brute_settings = chosen(brute_config)
    greedy_settings = chosen(greedy_config)
    argus = case["argus"]
    brute_value = reward.value(brute_settings, tracks)
    argus_exact_value = reward.value(argus["exact_settings"], tracks)
    return {
        "joint_settings": math.prod(len(l) for l in case["looks"]),
        "stonesoup_brute_force_settings": brute_settings,
        "stonesoup_brute_force_nats": brute_value,
        "stonesoup_brute_force_ms": brute_s * 1e3,
        "stonesoup_greedy_settings": greedy_settings,
        "stonesoup_greedy_nats": reward.value(greedy_settings, tracks),
        "stonesoup_greedy_ms": greedy_s * 1e3,
        "argus_exact_settings": argus["exact_settings"],
        "argus_exact_nats": argus["exact_total_nats"],
        "argus_exact_nats_here": argus_exact_value,
        "argus_exact_ms": argus["exact_ms"],
        "argus_greedy_settings": argus["greedy_settings"],
        "argus_greedy_nats": argus["greedy_total_nats"],
        "argus_greedy_ms": argus["greedy_ms"],
        "exact_choices_equal": brute_settings == argus["exact_settings"],
        "exact_values_agree": abs(brute_value - argus["exact_total_nats"]) <= 1e-9 * max(1.0, abs(brute_value)),
        "speedup_exact_vs_brute_force": brute_s * 1e3 / argus["exact_ms"],
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("case")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    with open(args.case) as f:
        case = json.load(f)
    r = run(case)
    if args.json:
        print(json.dumps(r))
    else:
        print(f"joint settings: {r['joint_settings']}")
        print(
            f"exact:  argus {r['argus_exact_settings']} {r['argus_exact_nats']:.12f} nats in "
            f"{r['argus_exact_ms']:.3f} ms; Stone Soup brute force {r['stonesoup_brute_force_settings']} "
            f"{r['stonesoup_brute_force_nats']:.12f} nats in {r['stonesoup_brute_force_ms']:.1f} ms "
            f"(argus {r['speedup_exact_vs_brute_force']:.0f}x faster)"
        )
        print(
            f"greedy: argus {r['argus_greedy_settings']} {r['argus_greedy_nats']:.12f} nats in "
            f"{r['argus_greedy_ms']:.3f} ms; Stone Soup greedy (one camera at a time) "
            f"{r['stonesoup_greedy_settings']} {r['stonesoup_greedy_nats']:.12f} nats in "
            f"{r['stonesoup_greedy_ms']:.1f} ms"
        )
        print(f"stonesoup-referee: exact choices {'equal' if r['exact_choices_equal'] else 'DIFFER'}, "
              f"values {'agree' if r['exact_values_agree'] else 'DISAGREE'}")
    return 0 if r["exact_choices_equal"] and r["exact_values_agree"] else 1


if __name__ == "__main__":
    sys.exit(main())
