"""CSV scalar logs across resumes: trimming past the restored step, last write wins."""

from easrl.train.scalar_logs import read_scalar_log, trim_scalar_logs


def test_overlapping_stretch_of_an_untrimmed_resume_reads_once(tmp_path):
    """Logs written before the trainer trimmed them: the resumed stretch replaces the old."""
    log = tmp_path / "success_rate.csv"
    log.write_text("100,0.1\n200,0.2\n300,0.3\n150,0.5\n250,0.6\n350,0.7\n")
    assert read_scalar_log(log) == [(100.0, 0.1), (150.0, 0.5), (250.0, 0.6), (350.0, 0.7)]


def test_trim_keeps_rows_up_to_the_step_and_skips_broken_lines(tmp_path):
    scalars = tmp_path / "exp" / "scalars"
    (scalars / "eval").mkdir(parents=True)
    (scalars / "eval" / "success_rate.csv").write_text("10,0.0\n20,0.5\n30,1.0\n4")  # 4: cut short
    (scalars / "alpha.csv").write_text("5,0.1\n")
    assert trim_scalar_logs(tmp_path, max_step=20) == 2
    assert (scalars / "eval" / "success_rate.csv").read_text() == "10,0.0\n20,0.5\n"
    assert (scalars / "alpha.csv").read_text() == "5,0.1\n"  # untouched
    assert trim_scalar_logs(tmp_path / "missing", max_step=0) == 0
