"""Study reports: figures, the best/worst table, option checks."""

from __future__ import annotations

import pytest
from support.study import grid_study

from tdcr_sys import study as st
from tdcr_sys.cli import main


def test_report_writes_plots_and_best_worst_table(tmp_path):
    out = tmp_path / "grid"
    study = grid_study(sample=st.Sample(count=2, seed=5, params={"dist_phase": st.Uniform(0, 6)}))
    st.run_study(study, out, workers=1)
    # every case counts as "at the limits"; a low resolution (the files are what is checked)
    rep = st.report(out, margin_mm=100.0, dpi=50)
    names = {p.name for p in rep.files}
    assert {"vs_kp.png", "vs_omega_max.png", "vs_dist_phase.png", "report.md"} <= names
    assert "heatmap_max_error_mm__kp__omega_max.png" in names
    for p in rep.files:
        assert p.stat().st_size > 1000
    assert "8 at the tendon limits" in rep.markdown
    assert "## Best 5 by max_error_mm" in rep.markdown and "## Worst 5" in rep.markdown
    assert (out / "report.md").read_text() == rep.markdown
    assert main(["study", "report", str(out), "--x", "omega_max", "--y", "kp", "--dpi", "50"]) == 0
    assert (out / "heatmap_max_error_mm__omega_max__kp.png").exists()
    assert main(["study", "report", str(out), "--rank", "nope"]) == 2


def test_report_same_x_and_y_is_an_error(tmp_path):
    """--x kp --y kp used to write no heat map and say nothing."""
    out = tmp_path / "grid"
    st.run_study(grid_study(base=st.Base(duration=0.02)), out, workers=1)
    with pytest.raises(ValueError, match="--x and --y: give two different parameters"):
        st.report(out, x="kp", y="kp")
