"""Output paths checked before work; files written whole."""

import os

import pytest

from drake_bridge.errors import UsageError
from drake_bridge.outputs import check_out_file, prepare_out_dir, write_text


def test_an_output_folder_is_made_or_refused(tmp_path):
    assert prepare_out_dir(tmp_path / "a" / "b").is_dir()
    (tmp_path / "f").write_text("x")
    with pytest.raises(UsageError, match="--out .*/f is a file; give a folder"):
        prepare_out_dir(tmp_path / "f")
    if os.geteuid() != 0:   # root writes anywhere
        (tmp_path / "ro").mkdir(mode=0o500)
        with pytest.raises(UsageError, match="cannot write there"):
            prepare_out_dir(tmp_path / "ro")


def test_an_output_file_replaces_only_what_is_ours(tmp_path):
    theirs = tmp_path / "theirs.json"
    theirs.write_text("{}")
    with pytest.raises(UsageError, match="exists and was not written by this command"):
        check_out_file(theirs, "--out")
    assert check_out_file(theirs, "--out", force=True) == theirs
    assert check_out_file(theirs, "--out", ours=lambda p: True) == theirs
    with pytest.raises(UsageError, match="is this run's own input"):
        check_out_file(theirs, "--out", force=True, protect=[str(theirs)])
    with pytest.raises(UsageError, match="is a folder; give a file name"):
        check_out_file(tmp_path, "--out")
    assert check_out_file(tmp_path / "new" / "cal.json", "--out").parent.is_dir()


def test_a_file_is_written_whole_or_not_at_all(tmp_path):
    path = tmp_path / "report.json"
    write_text(path, "first")
    assert path.read_text() == "first"

    class Boom:
        def __str__(self):
            raise KeyboardInterrupt
    with pytest.raises(TypeError):
        write_text(path, Boom())   # the write fails half-way: the old file stays
    assert path.read_text() == "first"
    assert [p.name for p in tmp_path.iterdir()] == ["report.json"]   # no temporary left


def test_written_files_get_the_usual_permissions(tmp_path):
    import os
    import stat

    from drake_bridge.outputs import write_text

    mask = os.umask(0o022)
    try:
        path = write_text(tmp_path / "a.json", "{}")
    finally:
        os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644
