"""The one check of an output path before any work (softjet_env/atomic_files.py).

CI runs as root, for whom permission bits do not forbid writing: the unwritable cases use paths no
user can write (under /proc, under an existing file).
"""

from __future__ import annotations

import pytest

from softjet_env.atomic_files import check_output_dir, check_output_file
from softjet_env.errors import ParameterError


def test_a_file_under_a_new_folder_is_accepted_and_nothing_is_created(tmp_path):
    target = tmp_path / "a" / "b" / "result.json"
    assert check_output_file(target, suffixes=(".json",)) == target
    assert not (tmp_path / "a").exists()


@pytest.mark.parametrize(("path", "first_words"), [
    ("{tmp}/f.txt/x.json", "--out: cannot write"),          # the parent is a file
    ("/proc/softjet-no/x.json", "--out: cannot write"),      # /proc: nobody can create there
    ("{tmp}", "--out: "),                                   # a folder where a file is wanted
    ("{tmp}/x.txt", "--out: "),                              # the suffix
])
def test_output_file_refusals_name_the_key(tmp_path, path, first_words):
    (tmp_path / "f.txt").write_text("")
    with pytest.raises(ParameterError) as err:
        check_output_file(path.format(tmp=tmp_path), suffixes=(".json",))
    assert str(err.value).startswith(first_words)
    assert err.value.key == "--out"


def test_output_file_that_exists_is_refused_only_without_overwrite(tmp_path):
    (tmp_path / "r.csv").write_text("x")
    assert check_output_file(tmp_path / "r.csv", key="--csv") == tmp_path / "r.csv"
    with pytest.raises(ParameterError, match=r"^--csv: .* exists"):
        check_output_file(tmp_path / "r.csv", key="--csv", overwrite=False)


def test_output_dir_refusals(tmp_path):
    (tmp_path / "f.txt").write_text("")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    with pytest.raises(ParameterError, match="is a file, not a folder"):
        check_output_dir(tmp_path / "f.txt")
    with pytest.raises(ParameterError, match="'.*f.txt' is a file, not a folder"):
        check_output_dir(tmp_path / "f.txt" / "sub")
    with pytest.raises(ParameterError, match="not writable"):
        check_output_dir("/proc/softjet-no/run")
    with pytest.raises(ParameterError, match="not empty"):
        check_output_dir(tmp_path / "full", must_be_empty=True)
    assert check_output_dir(tmp_path / "full") == tmp_path / "full"
    assert check_output_dir(tmp_path / "new" / "run", must_be_empty=True) == tmp_path / "new" / "run"
    assert not (tmp_path / "new").exists()
