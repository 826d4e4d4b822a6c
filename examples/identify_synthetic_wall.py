"""Identify a synthetic Kelvin-Voigt wall (docs/theory.md §2.11) and print the batch estimates.

    python examples/identify_synthetic_wall.py

Expected: K_yy close to k_E K_v / (k_E + K_v) = 690.3 N/m and -c_y / K_yy close to the
wall height 0.49497 m, with two discontinuities at the contact changes.
"""

from impedance_pbd.control import apparent_stiffness
from impedance_pbd.logs import DemonstrationLog
from impedance_pbd.perception import EstimatorParams, PlaneContactScenario, identify


def main() -> None:
    scenario = PlaneContactScenario()  # KV wall, k_E = 5e4 N/m, b_E = 25 N s/m
    t, position, force = scenario.log_arrays()
    params = EstimatorParams.simulation()  # axes xy, A = 0.1, model-mismatch detector

    log = DemonstrationLog(t=t, position=position, force=force, source="synthetic wall")
    ident = identify(log, params)
    for d in ident.discontinuities:
        print(f"discontinuity: onset {d.onset_time:.3f} s, detected {d.detection_time:.3f} s")
    for seg in ident.contact_segments:
        K, c = seg.batch.K, seg.batch.c
        print(f"contact {seg.start_time:.3f}-{seg.end_time:.3f} s: K_yy = {K[1, 1]:.2f} N/m "
              f"(expected {apparent_stiffness(5e4, 700.0):.2f}), -c_y/K_yy = "
              f"{-c[1] / K[1, 1]:.5f} m, normal {seg.normal.round(4)}")


if __name__ == "__main__":
    main()
