"""The documentation site: it builds strict, and every registered lab has its page."""

import html
import subprocess
import sys

from grader.curves import CURVE_CHECKS, lab_envs
from grader.labs import CHECKS
from spinup_lite.algos import LABS
from tools import docs_site

from .helpers import ROOT


def test_the_site_builds_strict_with_one_page_per_lab(tmp_path):
    """mkdocs build --strict (a broken link, a missing page or a failing generator fails it);
    each registered lab's page has the same sections, every one of its checks, its commands
    and the reference's plots of the envs it is graded on."""
    site = tmp_path / "site"
    built = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert built.returncode == 0, built.stderr
    assert {p.parent.name for p in (site / "labs").glob("*/index.html")} == set(LABS)
    for lab in LABS:
        page = (site / "labs" / lab / "index.html").read_text()
        for section in docs_site.SECTIONS:
            assert html.escape(section, quote=False) in page or section in page, (lab, section)
        for check in CHECKS + CURVE_CHECKS:
            if check.lab == lab:
                assert check.name in page, (lab, check.name)
        assert f"--algo {lab} --exp_name first_exp_{lab}" in page
        for env_id in lab_envs(lab):
            assert f"assets/results/{env_id}.png" in page, (lab, env_id)
            assert (site / "assets" / "results" / f"{env_id}.png").is_file()
