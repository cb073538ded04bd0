"""KNMI wind ingestion: layouts, conventions, shear, calm/variable, bad input."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from conftest import KNMI_CSV, KNMI_RAW
from uastpr.inputs.wind import WindError, direction_to_uv, ingest_knmi, read_knmi, to_reference_height

OFFICIAL = """\
BRON: KONINKLIJK NEDERLANDS METEOROLOGISCH INSTITUUT (KNMI)
Opmerking: door stationsverplaatsingen en veranderingen in waarneemmethodieken zijn deze tijdreeksen van uurwaarden mogelijk inhomogeen!

STN         LON(east)   LAT(north)  ALT(m)      NAAM
344         4.447       51.962      -4.30       Rotterdam

YYYYMMDD = datum (YYYY=jaar,MM=maand,DD=dag) / date (YYYY=year,MM=month,DD=day)
DD       = Windrichting (in graden)
FH       = Uurgemiddelde windsnelheid (in 0.1 m/s)

# STN,YYYYMMDD,   HH,   DD,   FH,   FF,   FX
  344,20130101,    1,  270,   50,   60,  100
  344,20130101,    2,   90,   50,   60,  100
  344,20130101,    3,    0,    0,    0,    0
  344,20130101,    4,  990,   20,   20,   30
  344,20130101,    5,     ,   40,   40,   50
  344,20130101,    6,  360,  120,  130,  180
  344,20130101,    7,  180,   10,   10,   20
"""  # noqa: E501 (the KNMI header verbatim)


def _write(tmp_path, text, name="k.txt"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_official_layout_and_direction_convention(tmp_path):
    t, s = ingest_knmi(_write(tmp_path, OFFICIAL), seed=1, shear_exponent=0.27)
    assert s["rows_read"] == 7 and s["dropped_blank"] == 1 and len(t) == 6
    f = (120 / 10) ** 0.27
    # DD = 270: wind FROM the west blows TOWARDS +x
    assert t.loc[0, "u120_ms"] == pytest.approx(5.0 * f) and t.loc[0, "v120_ms"] == pytest.approx(0.0, abs=1e-12)
    # DD = 90 (from the east) blows towards -x; DD = 360 (from the north) towards -y
    assert t.loc[1, "u120_ms"] == pytest.approx(-5.0 * f)
    assert t.loc[4, "v120_ms"] == pytest.approx(-12.0 * f) and t.loc[4, "u120_ms"] == pytest.approx(0, abs=1e-12)
    assert t.loc[5, "v120_ms"] == pytest.approx(1.0 * f)
    # calm is zero wind; variable gets a direction but keeps its speed
    assert t.loc[2, "calm"] and t.loc[2, "speed120_ms"] == 0 and t.loc[2, "u120_ms"] == 0
    assert t.loc[3, "variable"] and np.hypot(t.loc[3, "u120_ms"], t.loc[3, "v120_ms"]) == pytest.approx(2.0 * f)
    assert t.loc[0, "time_utc"] == pd.Timestamp("2013-01-01 01:00")
    # 12 m/s at 10 m is 23.5 m/s at 120 m: above the cut-off, flagged and kept
    assert t.loc[4, "above_cutoff"] and t["above_cutoff"].sum() == 1


def test_variable_direction_is_seeded():
    a = direction_to_uv(1.0, 90.0)
    assert a[0] == pytest.approx(-1.0)


def test_variable_direction_reproducible(tmp_path):
    p = _write(tmp_path, OFFICIAL)
    t1, _ = ingest_knmi(p, seed=7)
    t2, _ = ingest_knmi(p, seed=7)
    t3, _ = ingest_knmi(p, seed=8)
    assert t1.loc[3, "dd_deg"] == t2.loc[3, "dd_deg"] != t3.loc[3, "dd_deg"]


def test_bare_csv_with_and_without_header(tmp_path):
    rows = "344,20130101,1,270,50\n344,20130101,2,180,30\n"
    t1, _ = ingest_knmi(_write(tmp_path, rows, "a.csv"), seed=1)
    t2, _ = ingest_knmi(_write(tmp_path, "STN,YYYYMMDD,HH,DD,FH\n" + rows, "b.csv"), seed=1)
    pd.testing.assert_frame_equal(t1, t2)
    assert t1.loc[1, "v120_ms"] > 0


def test_cutoff_keeps_an_hour_exactly_at_it_and_calm_is_still(tmp_path):
    """At or below the cut-off is flyable (Blom §5.3): with α = 0 an FH of 100 is exactly 10 m/s
    at 120 m and not above it, 101 is.  A calm hour (DD = 0) is zero wind whatever FH says."""
    rows = "344,20130101,1,270,100\n344,20130101,2,270,101\n344,20130101,3,0,50\n"
    t, s = ingest_knmi(_write(tmp_path, rows, "c.csv"), seed=1, shear_exponent=0.0, cutoff_speed_ms=10.0)
    assert t["speed120_ms"].tolist() == [10.0, 10.1, 0.0]
    assert t["above_cutoff"].tolist() == [False, True, False]
    assert t.loc[2, "speed10_ms"] == 0.0 and t.loc[2, "u120_ms"] == 0.0 and t.loc[2, "v120_ms"] == 0.0
    assert s["calm_hours"] == 1 and s["above_cutoff_hours"] == 1


def test_shear_power_law():
    assert to_reference_height(5.0, 10.0, 0.27) == pytest.approx(5.0 * 12 ** 0.27)
    assert to_reference_height(5.0, 10.0, 0.0) == 5.0
    assert to_reference_height(4.0, 120.0, 0.27) == pytest.approx(4.0)


def test_malformed_row_reports_line(tmp_path):
    text = OFFICIAL.replace("  344,20130101,    6,  360,  120,  130,  180",
                            "  344,20130101,    6,  3x0,  120,  130,  180")
    with pytest.raises(WindError, match=r"k\.txt:17: malformed row"):
        read_knmi(_write(tmp_path, text))


def test_too_many_fields_reports_line(tmp_path):
    with pytest.raises(WindError, match=r"k\.txt:2: malformed row"):
        read_knmi(_write(tmp_path, "344,20130101,1,270,50\n344,20130101,2,270,50,1\n"))


def test_out_of_range_values(tmp_path):
    with pytest.raises(WindError, match=r":1: HH=25"):
        read_knmi(_write(tmp_path, "344,20130101,25,270,50\n"))
    with pytest.raises(WindError, match=r":1: DD=400"):
        read_knmi(_write(tmp_path, "344,20130101,1,400,50\n"))


def test_a_calm_code_at_gale_force_is_refused_naming_the_line_and_a_light_one_kept_calm(tmp_path):
    with pytest.raises(WindError, match=r"k\.txt:2: DD=0 \(calm\) with FH=200 \(20 m/s\): no calm hour has that mean "
                                        r"speed; expected FH <= 50"):
        read_knmi(_write(tmp_path, "344,20130101,1,270,50\n344,20130101,2,0,200\n"))
    # KNMI's DD is the last 10 minutes' and FH the hour's mean: DD = 0 with FH = 10 is a real calm hour
    table, _ = ingest_knmi(_write(tmp_path, "344,20130101,1,270,50\n344,20130101,2,0,10\n"), seed=1)
    assert table["calm"].tolist() == [False, True] and table["speed120_ms"].iloc[1] == 0.0


def test_the_real_knmi_record_has_only_light_calm_hours():
    raw, _ = read_knmi(KNMI_RAW)
    calm = raw[raw["DD"] == 0]
    assert len(calm) == 818 and calm["FH"].max() == 30


def test_no_usable_hour(tmp_path):
    with pytest.raises(WindError, match="no usable hour"):
        ingest_knmi(_write(tmp_path, "344,20130101,1,,50\n344,20130101,2,270,\n"), seed=1)
    with pytest.raises(WindError, match="no usable hour"):
        ingest_knmi(_write(tmp_path, "344,20130101,1,270,200\n"), seed=1)
    with pytest.raises(WindError, match="no data rows"):
        ingest_knmi(_write(tmp_path, "# nothing here\n"), seed=1)


def test_repeated_hour_is_refused_naming_line_and_hour(tmp_path):
    # 100 copies of one hour are one hour, not 100: refused at the first repeat (line 2)
    with pytest.raises(WindError, match=r"k\.txt:2: hour YYYYMMDD=20130101 HH=1 repeats line 1 \(99 repeated"):
        read_knmi(_write(tmp_path, "344,20130101,1,270,50\n" * 100))
    # a concatenated official file: the first row of the second copy (line 19) repeats line 12
    with pytest.raises(WindError, match=r"k\.txt:19: hour YYYYMMDD=20130101 HH=1 repeats line 12 \(7 repeated"):
        read_knmi(_write(tmp_path, OFFICIAL + OFFICIAL.split("FX\n", 1)[1]))
    # a row with a blank DD still holds its hour
    with pytest.raises(WindError, match=r":2: hour YYYYMMDD=20130101 HH=5 repeats line 1"):
        read_knmi(_write(tmp_path, "344,20130101,5,,40\n344,20130101,5,270,40\n"))


def test_two_stations_in_one_file_are_refused(tmp_path):
    with pytest.raises(WindError, match=r":3: hour YYYYMMDD=20130101 HH=1 repeats line 1 .*station \(215, 344\)"):
        read_knmi(_write(tmp_path, "344,20130101,1,270,50\n344,20130101,2,270,50\n215,20130101,1,200,40\n"))


def test_distinct_hours_on_distinct_days_are_kept(tmp_path):
    t, counts = read_knmi(_write(tmp_path, "344,20130101,24,270,50\n344,20130102,1,270,50\n344,20130102,24,90,5\n"))
    assert len(t) == 3 and counts["rows"] == 3


def test_real_knmi_344_facts():
    t, s = ingest_knmi(KNMI_RAW, seed=1)
    assert len(t) == 52584 and s["calm_hours"] == 818 and s["variable_hours"] == 163
    assert s["mean_speed10_ms"] == pytest.approx(4.28, abs=0.01)
    assert s["calm_share"] == pytest.approx(0.016, abs=0.001)
    want = [.063, .061, .081, .068, .038, .061, .126, .135, .142, .107, .058, .060]
    np.testing.assert_allclose(s["sector_shares_from"], want, atol=0.0015)
    t2, _ = ingest_knmi(KNMI_CSV, seed=1)
    pd.testing.assert_frame_equal(t, t2)
