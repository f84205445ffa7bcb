from pathlib import Path

import pandas as pd
import pytest

from jawlab.paper import published

SHARED = Path(__file__).resolve().parents[2] / "shared" / "paper" / "table4_published.csv"


def test_packaged_table4_is_the_paper_table():
    t = published.table4()
    assert len(t) == 120 and set(t.location) == {"tooth", "tmj_left"}
    row = t.query("parameter == 'temporalis_origin' and direction == 'retraction' and location == 'tooth'")
    assert (row.min_N.item(), row.max_N.item(), row.percent.item()) == (14, 205, 193)


@pytest.mark.skipif(not SHARED.exists(), reason="the shared paper folder is not beside this clone")
def test_packaged_copy_equals_the_shared_source():
    pd.testing.assert_frame_equal(published.table4(), pd.read_csv(SHARED))
