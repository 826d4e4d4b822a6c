"""The thesis's own numbers and their reproduction (sections 5.1 and 5.2).

:func:`reproduce` runs a built-in thesis scenario and returns every figure the
thesis reports beside the one obtained, with its unit, criterion and verdict
(``impedance-pbd reproduce``).  The scenarios themselves are the built-in
``thesis-*`` files of :mod:`impedance_pbd.scenarios`.
"""

from impedance_pbd.thesis._reproduce import (
    THESIS_SCENARIOS,
    Reproduction,
    quantity,
    reproduce,
    verdict,
)

__all__ = ["THESIS_SCENARIOS", "Reproduction", "reproduce", "quantity", "verdict"]
