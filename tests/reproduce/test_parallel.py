"""``reproduce --workers``: sections side by side on spawned processes give the files of one process, byte for byte."""
import os

from reproduce.report import SECTIONS, NEEDS, reproduce, section_arithmetic, section_groups, section_storage


def test_sections_that_share_data_run_in_one_group_in_report_order():
    names = [name for name, _ in SECTIONS]
    groups = section_groups(names)
    assert sorted(i for g in groups for i in g) == list(range(len(names)))
    where = {i: k for k, g in enumerate(groups) for i in g}
    for name, deps in NEEDS.items():
        for dep in deps:
            assert where[names.index(name)] == where[names.index(dep)]
            assert names.index(dep) < names.index(name)
    assert all(g == sorted(g) for g in groups)
    assert len(groups[0]) == max(len(g) for g in groups) >= 4      # the error-model chain starts first
    assert section_groups(["a", "b"]) == [[0], [1]]


def test_two_workers_write_the_bytes_of_one_process(tmp_path, ws):
    sections = [("arithmetic, Fig. 1", section_arithmetic), ("Table 5a", section_storage)]
    ticks = {1: [], 2: []}
    files = {}
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        files[workers] = reproduce(str(out), ws, sections=sections, workers=workers, progress=ticks[workers].append)
    assert files[1] == files[2] and "REPORT.md" in files[1] and "table_5a.json" in files[1]
    for f in files[1]:
        assert (tmp_path / "w1" / f).read_bytes() == (tmp_path / "w2" / f).read_bytes(), f
    assert sum(ticks[2]) == sum(ticks[1]) > 0                 # every tick of the workers reaches the bar
    assert sorted(os.listdir(tmp_path)) == ["w1", "w2"]       # no work directory left
