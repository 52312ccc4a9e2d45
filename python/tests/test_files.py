"""Dataset.to_csv obeys the library's file rules (issue 33.2): a FIFO, or a link to one, is
written in place and stays a FIFO (a FIFO stands for /dev/null, which a test run as root must
not risk); a folder is refused with ValueError, and nothing is left beside them."""

import os
import stat
import threading

import pytest


def _drain(path, into):
    with open(path, "rb") as f:
        into.append(f.read())


@pytest.mark.parametrize("through_link", [False, True])
def test_to_csv_writes_a_fifo_in_place(tmp_path, obstacle_data, through_link):
    pipe = tmp_path / "pipe"
    os.mkfifo(pipe)
    target = pipe
    if through_link:
        target = tmp_path / "link.csv"
        target.symlink_to(pipe)
    got = []
    reader = threading.Thread(target=_drain, args=(pipe, got))
    reader.start()
    obstacle_data.to_csv(target)
    reader.join(timeout=30)
    assert got and got[0].startswith(b"tile_col,tile_row,x,y,")
    assert got[0].count(b"\n") == len(obstacle_data) + 1
    assert stat.S_ISFIFO(os.lstat(pipe).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == (["link.csv", "pipe"] if through_link else ["pipe"])


def test_to_csv_refuses_a_folder_and_leaves_it(tmp_path, obstacle_data):
    folder = tmp_path / "d.csv"
    folder.mkdir()
    with pytest.raises(ValueError, match="a folder"):
        obstacle_data.to_csv(folder)
    assert folder.is_dir() and not any(folder.iterdir())
    assert [p.name for p in tmp_path.iterdir()] == ["d.csv"]
