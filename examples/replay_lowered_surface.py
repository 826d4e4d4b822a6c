"""Run the demonstration pipeline and compare the replay force with (6.8).

    python examples/replay_lowered_surface.py

The replay plan presses ``F_demo / k_f`` into the demonstrated surface (F.4); on a surface
lowered by 2 cm the force drops by about ``k_E k_f / (k_E + k_f) * 0.02 m`` (6.7)-(6.8).
"""

from impedance_pbd.control import apparent_stiffness
from impedance_pbd.pipeline import load_task, run_task


def main() -> None:
    task = load_task("wipe-laboratory")
    result = run_task(task, progress=print)
    by_name = {r.perturbation.name: r for r in result.replays}
    nominal, lowered = by_name["nominal"], by_name["lowered"]
    k_app = apparent_stiffness(lowered.environment.law.stiffness, task.design.k_f)
    drop = nominal.evaluation.mean_force_replay - lowered.evaluation.mean_force_replay
    print(f"mean force: demonstrated {nominal.evaluation.mean_force_demo:.2f} N, "
          f"replayed {nominal.evaluation.mean_force_replay:.2f} N (nominal), "
          f"{lowered.evaluation.mean_force_replay:.2f} N (lowered 2 cm)")
    print(f"force drop {drop:.2f} N, predicted by (6.8): {k_app * 0.02:.2f} N")


if __name__ == "__main__":
    main()
