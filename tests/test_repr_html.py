"""Notebook representations of the result objects (issue 12)."""

from __future__ import annotations

from html.parser import HTMLParser

import pytest

from impedance_pbd.pipeline import load_task, run_task


class _Cells(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.text: list[str] = []
        self.open = 0

    def handle_starttag(self, tag, attrs):
        self.open += 1

    def handle_endtag(self, tag):
        self.open -= 1

    def handle_data(self, data):
        if data.strip():
            self.text.append(data.strip())


@pytest.fixture(scope="module")
def result():
    return run_task(load_task("wipe-laboratory"))


def _parse(html: str) -> _Cells:
    p = _Cells()
    p.feed(html)
    assert p.open == 0  # every tag closed
    return p


def test_every_result_has_a_summary(result):
    ident = _parse(result.identification._repr_html_())
    assert "Identification" in ident.text and "contact" in ident.text
    k = max(result.identification.contact_segments, key=lambda s: s.n_samples)
    assert f"{k.apparent_stiffness:.4g}" in ident.text
    plan = _parse(result.plan._repr_html_())
    assert "Replay plan" in plan.text
    assert any("100 Hz" in t for t in plan.text)
    sim = _parse(result.replays[0].sim._repr_html_())
    assert "Simulation result" in sim.text
    task = _parse(result._repr_html_())
    for r in result.replays:
        assert r.perturbation.name in task.text


def test_text_is_escaped():
    from impedance_pbd._html import html_summary

    out = html_summary("<b>", [("a&b", "<script>")])
    assert "<script>" not in out and "&lt;script&gt;" in out
