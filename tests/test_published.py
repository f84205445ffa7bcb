from pathlib import Path

import pandas as pd
import pytest

from jawlab.paper import published

SHARED = Path(__file__).resolve().parents[2] / "shared" / "paper" / "table4_published.csv"
#: SHA-256 of the paper's Table 4 as the project received it (shared/paper/table4_published.csv,
#: compared cell by cell with the paper's text when it was packaged): the packaged copy must
#: stay byte for byte that file, in a clone with no shared folder beside it too.
RECEIVED_SHA256 = "8644be48488312e707604a0655d56479c3eed86a46e623ce5905b9731304bdbe"


def test_packaged_table4_is_the_paper_table():
    t = published.table4()
    assert len(t) == 120 and set(t.location) == {"tooth", "tmj_left"}
    row = t.query("parameter == 'temporalis_origin' and direction == 'retraction' and location == 'tooth'")
    assert (row.min_N.item(), row.max_N.item(), row.percent.item()) == (14, 205, 193)


def test_packaged_copy_is_the_table_received():
    import hashlib
    from importlib import resources

    data = resources.files("jawlab.data").joinpath("table4_published.csv").read_bytes()
    assert hashlib.sha256(data).hexdigest() == RECEIVED_SHA256


@pytest.mark.skipif(not SHARED.exists(), reason="the shared paper folder is not beside this clone")
def test_packaged_copy_equals_the_shared_source():
    pd.testing.assert_frame_equal(published.table4(), pd.read_csv(SHARED))
