"""ipb_msgs.safe_yaml: size limit, UTF-8 only, no alias expansion; every failure is YamlFileError."""
import time

import pytest

from ipb_msgs.safe_yaml import MAX_BYTES, YamlFileError, parse_yaml, read_yaml


def alias_bomb(levels=9, width=9):
    """A billion-laughs document: ``width ** levels`` leaves from a few hundred bytes."""
    parts = ["&a0 [" + ",".join(["l"] * width) + "]"]
    parts += [f"&a{k} [" + ",".join([f"*a{k - 1}"] * width) + "]" for k in range(1, levels)]
    return "gravity: [" + ", ".join(parts) + "]\n"


def test_plain_yaml_and_an_unused_anchor_parse():
    assert parse_yaml("a: &x 1\nb: [2, 3]\n") == {"a": 1, "b": [2, 3]}


def test_alias_bomb_fails_fast_with_the_alias_named():
    start = time.process_time()
    with pytest.raises(YamlFileError, match=r"alias \*a0 is not allowed"):
        parse_yaml(alias_bomb(), "bomb.yaml")
    assert time.process_time() - start < 5.0  # CPU time of this process: load-independent


def test_merge_key_alias_is_refused_too():
    with pytest.raises(YamlFileError, match="line 2"):
        parse_yaml("base: &b {m: 1}\ncart: {<<: *b}\n")


def test_file_over_the_limit_is_refused_before_parsing(tmp_path):
    path = tmp_path / "big.yaml"
    path.write_text("name: big\n" + "#\n" * (MAX_BYTES // 2 + 1))
    with pytest.raises(YamlFileError, match="limit"):
        read_yaml(path)


@pytest.mark.parametrize("content, message", [
    (bytes(range(256)), "not a UTF-8 text file"),
    (b"name: x\0\n", "NUL"),
    (b"cart: [unclosed", "not valid YAML at line"),
])
def test_binary_or_broken_file_is_one_line(tmp_path, content, message):
    path = tmp_path / "r.yaml"
    path.write_bytes(content)
    with pytest.raises(YamlFileError, match=message) as info:
        read_yaml(path)
    assert "\n" not in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(YamlFileError, match="cannot read"):
        read_yaml(tmp_path / "none.yaml")


@pytest.mark.parametrize("text, message", [
    ("a: " + "[" * 5000 + "]" * 5000, "nested deeper than 50 levels"),
    ("a: " + "{b: " * 60 + "1" + "}" * 60, "nested deeper than 50 levels"),
    ("a: 1" + "0" * 5000, "not usable YAML"),
    ("a: 1" + "0" * 400, "too large"),
])
def test_deep_nesting_and_huge_integers_are_one_line(text, message):
    with pytest.raises(YamlFileError, match=message) as err:
        parse_yaml(text, "x.yaml")
    assert "\n" not in str(err.value)


def test_block_nesting_within_the_limit_parses():
    text = "".join("  " * k + f"k{k}:\n" for k in range(20)) + "  " * 20 + "leaf: 1\n"
    assert parse_yaml(text)["k0"]["k1"]["k2"] is not None


def test_a_fifo_is_refused_without_opening_it(tmp_path):
    import os

    fifo = tmp_path / "rig.yaml"
    os.mkfifo(fifo)
    with pytest.raises(YamlFileError, match="a FIFO"):  # open() would block until a writer came
        read_yaml(fifo)
