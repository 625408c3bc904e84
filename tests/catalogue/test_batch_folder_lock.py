"""Catalogue (issue 9): a batch folder another batch is writing into (its lock held).

The batch folder and a run's output folder share one lock routine
(flexfmu.outdir.lock_exclusively); each case asserts the outcome class: "a clear error
naming the folder" (an OutputError, whose message says why) or "legal"."""
from __future__ import annotations

import pytest

from flexfmu.batch.runner import LOCK, BatchFolder
from flexfmu.outdir import OutputError


def test_a_second_batch_into_a_locked_folder_is_refused(tmp_path):
    first = BatchFolder(tmp_path / "b")
    try:
        with pytest.raises(OutputError) as e:
            BatchFolder(tmp_path / "b")
        assert str(tmp_path / "b") in str(e.value)
        assert "another flexfmu batch is writing into it (lock held); wait for it or choose another --out" \
            in str(e.value)
    finally:
        first.close()


def test_legal_the_folder_is_free_again_once_the_first_batch_closes(tmp_path):
    BatchFolder(tmp_path / "b").close()
    second = BatchFolder(tmp_path / "b")
    second.close()
    assert (tmp_path / "b" / LOCK).is_file() and (tmp_path / "b" / "members").is_dir()

