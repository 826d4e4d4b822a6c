"""Programming by demonstration end to end (thesis chapters 6.2, 6.3.2, appendix F.3).

demonstrate   a simulated kinesthetic demonstration (zero-gravity arm, virtual hand,
              sensor models) -> :class:`Demonstration` with a DemonstrationLog
design_plan   identification -> :class:`ReplayPlan` (normal by SVD, K_x (F.3),
              setpoints (F.4), smoothing and downsampling of docs/theory.md §5.4)
replay        a plan on an arm and a surface with Cartesian impedance control and
              force-hysteresis contact transitions -> SimResult
evaluate_replay  position/force errors, impact, contact losses
run_task      all of the above for a task scenario (TOML, see :mod:`._task`)
"""

from impedance_pbd.pipeline._demonstrate import Demonstration, demonstrate
from impedance_pbd.pipeline._design import design_plan, directional_matrix, smooth_demonstration
from impedance_pbd.pipeline._evaluate import ReplayEvaluation, count_contact_losses, evaluate_replay
from impedance_pbd.pipeline._hand import HandPath, human_path, minimum_jerk
from impedance_pbd.pipeline._plan import GainSet, ReplayPlan, read_plan_csv, read_plan_json
from impedance_pbd.pipeline._replay import check_torque_limits, replay, upsample_plan
from impedance_pbd.pipeline._run import (
    ReplayOutcome,
    TaskResult,
    identify_log,
    plan_from_log,
    predicted_force,
    replay_task,
    run_task,
    summarize,
    with_force_sign,
)
from impedance_pbd.pipeline._task import (
    TaskScenario,
    builtin_task_text,
    builtin_tasks,
    load_task,
    parse_task,
)

__all__ = [
    "Demonstration", "demonstrate", "design_plan", "directional_matrix",
    "smooth_demonstration", "ReplayEvaluation", "count_contact_losses", "evaluate_replay",
    "HandPath", "human_path", "minimum_jerk", "GainSet", "ReplayPlan", "read_plan_csv",
    "read_plan_json", "check_torque_limits", "replay", "upsample_plan", "ReplayOutcome",
    "TaskResult", "plan_from_log", "predicted_force", "replay_task", "run_task", "summarize",
    "TaskScenario", "builtin_task_text", "builtin_tasks", "load_task", "parse_task",
    "identify_log", "with_force_sign"]
