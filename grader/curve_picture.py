"""The picture of one curve check: the student's evaluated learning curves against the band.

Each grading seed's curve is the mean return the grader measured when it played
that run's saved policies (grader/evaluate.py), snapshot by snapshot; the band
is the reference's mean ± sd at the same snapshots over its band seeds
(``curve`` in results/bands.json, from ``python -m grader.make_results``). The
check itself compares one number, the mean of the student's curves, with the
threshold: both are drawn as horizontal lines, so the picture shows how far a
failing curve is from passing, and where it falls behind.

The local grader writes each picture as a PNG beside its report, and
results.json embeds it in the check's output (:func:`html`), which Gradescope
shows; a picture is a few tens of kB, and the report keeps its pictures under
``PICTURES_BUDGET`` in all.
"""

from __future__ import annotations

import base64
import html as html_text
import io

import numpy as np

# Base64 characters of pictures that one results.json may hold: it stays under 1 MB.
PICTURES_BUDGET = 600_000


def draw(title: str, epochs: list[int], runs: dict[int, list[float]], band: dict) -> bytes:
    """A small PNG: each seed's curve (``runs``: seed -> mean return per snapshot, after
    ``epochs``), the band's mean ± sd, its threshold, and the mean of the seeds' curves."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure  # no pyplot: no global state, nothing to close

    x = [e + 1 for e in epochs]
    fig = Figure(figsize=(6.4, 3.0), dpi=80)
    ax = fig.add_subplot()
    curve = band.get("curve")
    if curve:
        mean, sd = np.asarray(curve["mean"]), np.asarray(curve["sd"])
        ax.fill_between(x, mean - sd, mean + sd, color="0.85", label="reference, mean ± sd")
        ax.plot(x, mean, color="0.5", lw=1)
    for seed, returns in runs.items():
        ax.plot(x, returns, marker="o", ms=3, lw=1.2, label=f"you, seed {seed}")
    yours = float(np.mean([r for returns in runs.values() for r in returns]))
    ax.axhline(band["threshold"], color="C3", ls="--", lw=1, label="passing needs this mean")
    ax.axhline(yours, color="k", ls=":", lw=1, label="the mean of your curves")
    ax.set(title=title, xlabel="epoch", ylabel="evaluated return", xticks=x)
    ax.title.set_fontsize(10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    fig.tight_layout()
    out = io.BytesIO()
    fig.savefig(out, format="png", pil_kwargs={"optimize": True})
    return out.getvalue()


def html(text: str, picture: bytes | None) -> str:
    """A check's output for Gradescope's ``html`` format: the text as it is, then the picture."""
    body = f'<pre style="white-space: pre-wrap">{html_text.escape(text)}</pre>'
    if picture:
        data = base64.b64encode(picture).decode("ascii")
        body += f'<img alt="your learning curves" src="data:image/png;base64,{data}">'
    return body


def embedded_size(picture: bytes) -> int:
    """Base64 characters that ``picture`` takes in :func:`html`."""
    return 4 * ((len(picture) + 2) // 3)
