"""ipb_msgs.outputs.Outputs: outputs appear only on success, never onto an input."""
from pathlib import Path

import pytest

from ipb_msgs.outputs import Outputs, temporary_name
from ipb_msgs.paths import PathError


def test_temporary_name_is_a_hidden_sibling_with_the_same_suffix(tmp_path):
    temp = temporary_name(tmp_path / "video.mkv")
    assert temp.parent == tmp_path and temp.name.startswith(".video.mkv.part-") and temp.suffix == ".mkv"


def test_success_renames_every_written_output(tmp_path):
    with Outputs(out=tmp_path / "a.mcap", json=tmp_path / "a.json", report=None) as outs:
        Path(outs.out).write_text("bag")
        Path(outs.json).write_text("{}")
        assert outs.report is None and not (tmp_path / "a.mcap").exists()
    assert (tmp_path / "a.mcap").read_text() == "bag" and (tmp_path / "a.json").read_text() == "{}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "a.mcap"]


@pytest.mark.parametrize("error", [ValueError, KeyboardInterrupt])
def test_failure_or_interrupt_leaves_nothing_and_keeps_an_old_file(tmp_path, error):
    (tmp_path / "a.mcap").write_text("old")
    with pytest.raises(error):
        with Outputs(out=tmp_path / "a.mcap", json=tmp_path / "a.json") as outs:
            Path(outs.out).write_text("half")
            raise error("stopped")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mcap"]
    assert (tmp_path / "a.mcap").read_text() == "old"


def test_a_directory_output_is_merged_into_an_existing_folder(tmp_path):
    (tmp_path / "suite").mkdir()
    (tmp_path / "suite" / "keep.txt").write_text("mine")
    (tmp_path / "suite" / "case.mcap").write_text("old")
    with Outputs(directories=("out_dir",), out_dir=tmp_path / "suite") as outs:
        Path(outs.out_dir).mkdir()
        (Path(outs.out_dir) / "case.mcap").write_text("new")
    assert {p.name: p.read_text() for p in (tmp_path / "suite").iterdir()} == {"keep.txt": "mine",
                                                                               "case.mcap": "new"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["suite"]


def test_made_parents_are_removed_again_on_failure(tmp_path):
    with pytest.raises(RuntimeError):
        with Outputs(make_parents=True, rig_out=tmp_path / "a" / "b" / "rig.yaml") as outs:
            Path(outs.rig_out).write_text("rig")
            raise RuntimeError
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kwargs, message", [
    ({"out": "IN"}, r"--out .* is the input"),
    ({"json": "LINK"}, r"--json .* is the input"),
    ({"out": "DIR"}, "is a directory, not a file"),
    ({"out": "DIR/no/x.mcap"}, r"cannot write \(folder .* does not exist\)"),
    ({"report": "FILE"}, "exists and is not a directory"),
])
def test_bad_outputs_are_refused_before_any_work(tmp_path, kwargs, message):
    src = tmp_path / "in.mcap"
    src.write_text("input")
    (tmp_path / "link.mcap").symlink_to(src)
    (tmp_path / "file.txt").write_text("not a folder")
    paths = {"IN": str(src), "LINK": str(tmp_path / "link.mcap"), "FILE": str(tmp_path / "file.txt")}
    kwargs = {k: v.replace("DIR", str(tmp_path)) if v.startswith("DIR") else paths[v] for k, v in kwargs.items()}
    with pytest.raises(PathError, match=message):
        Outputs(inputs=[src], directories=("report",), **kwargs)
    assert src.read_text() == "input"


def test_labels_name_positional_outputs(tmp_path):
    src = tmp_path / "x.csv"
    src.write_text("t\n")
    with pytest.raises(PathError, match=r"^OUTPUT .*x.csv is the input"):
        Outputs(inputs=[src], labels={"output": "OUTPUT"}, output=src)
