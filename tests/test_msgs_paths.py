"""ipb_msgs.paths: regular-file inputs and outputs that are never an input."""
import os

import pytest

from ipb_msgs.paths import PathError, refuse_overlap, require_regular_file, same_file


@pytest.fixture
def files(tmp_path):
    data = tmp_path / "in.mcap"
    data.write_bytes(b"data")
    link = tmp_path / "link.mcap"
    link.symlink_to(data)
    hard = tmp_path / "hard.mcap"
    os.link(data, hard)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    return {"data": data, "link": link, "hard": hard, "fifo": fifo, "dir": tmp_path,
            "new": tmp_path / "new.mcap", "other": tmp_path / "sub" / ".." / "in.mcap"}


@pytest.mark.parametrize("name, same", [("data", True), ("link", True), ("hard", True), ("other", True),
                                        ("new", False), ("dir", False)])
def test_same_file_follows_links_and_inodes(files, name, same):
    (files["dir"] / "sub").mkdir(exist_ok=True)
    assert same_file(files[name], files["data"]) is same


@pytest.mark.parametrize("name", ["data", "link", "hard"])
def test_refuse_overlap_names_the_option_and_the_input(files, name):
    with pytest.raises(PathError, match=r"^--out .*\.mcap is the input .*in\.mcap; write the output"):
        refuse_overlap({"--out": files[name]}, ["thesis", None, files["data"]])


def test_refuse_overlap_accepts_new_outputs_and_presets(files):
    refuse_overlap({"--out": files["new"], "--json": None}, ["thesis", files["data"], None])


@pytest.mark.parametrize("name, message", [("fifo", "a FIFO"), ("dir", "is a directory")])
def test_require_regular_file_refuses_without_opening(files, name, message):
    with pytest.raises(PathError, match=message):  # a FIFO opened for reading would block for ever
        require_regular_file(files[name])


def test_require_regular_file_accepts_a_link_to_a_file_and_reports_a_missing_one(files):
    assert require_regular_file(files["link"]) == files["link"]
    with pytest.raises(FileNotFoundError):
        require_regular_file(files["new"])
