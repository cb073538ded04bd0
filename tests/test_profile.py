"""Nominal flight profiles (Blom 2021 Fig 4) against hand calculations and a slow reference."""

from dataclasses import replace

import numpy as np
import pytest

from uastpr.physics.profile import build_profiles, build_straight_profiles, reference_state
from uastpr.physics.ua import FlightHeights, UAType

SMALL = UAType(name="small", mass_kg=2.7, payload_max_kg=1.0, range_km=15, cruise_speed_ms=12,
               ascent_speed_ms=7.5, descent_speed_ms=6, frontal_area_m2=0.1, planform_area_m2=1.1)
LARGE = UAType(name="large", mass_kg=6.0, payload_max_kg=3.0, range_km=25, cruise_speed_ms=20,
               ascent_speed_ms=10, descent_speed_ms=8, frontal_area_m2=0.4, planform_area_m2=3.9)
CFG = FlightHeights(hover_height_m=50, cruise_height_m=120, inbound_extra_height_m=10)

STRAIGHT = np.array([[0.0, 0.0], [2000.0, 0.0]])
SHORT = np.array([[0.0, 0.0], [60.0, 80.0]])  # 100 m
L_SHAPE = np.array([[0.0, 0.0], [600.0, 0.0], [600.0, 800.0]])  # 1400 m, bend in cruise
EARLY_BEND = np.array([[0.0, 0.0], [50.0, 0.0], [50.0, 1000.0]])  # bend inside the climb
ZIGZAG = np.array([[10.0, 5.0], [130.0, 40.0], [130.0, 40.0], [-200.0, 300.0], [-180.0, 900.0]])
PATHS = [STRAIGHT, SHORT, L_SHAPE, EARLY_BEND, ZIGZAG]


def _phase_starts(prof, i):
    """Start time of each phase code of flight i (first segment of that phase)."""
    s0, s1 = prof.seg_start[i], prof.seg_end[i]
    codes = prof.phase[s0:s1]
    return {int(c): prof.t0[s0 + np.flatnonzero(codes == c)[0]] for c in np.unique(codes)}


def _length(pl):
    return float(np.sum(np.hypot(*np.diff(pl, axis=0).T)))


def test_straight_trip_durations_match_hand_calculation():
    # Small UA, 2000 m.  Outbound: hover-ascent 50/7.5 = 6.667 s; cruise-climb 70/7.5 =
    # 9.333 s over 12*9.333 = 112 m; cruise-descent 70/6 = 11.667 s over 140 m; cruise
    # (2000-112-140)/12 = 145.667 s; hover-descent 50/6 = 8.333 s: 181.667 s in all.
    # Inbound climbs 80 m: 10.667 s over 128 m, descends 13.333 s over 160 m, cruises
    # (2000-288)/12 = 142.667 s: again 181.667 s.  T = 363.333 s.
    prof = build_straight_profiles((0.0, 0.0), [2000.0], [0.0], [0.5], SMALL, CFG)
    assert prof.t_dest[0] == pytest.approx(181.0 + 2 / 3, abs=1e-9)
    assert prof.duration[0] == pytest.approx(363.0 + 1 / 3, abs=1e-9)
    starts = _phase_starts(prof, 0)
    hand = {0: 0.0, 1: 50 / 7.5, 2: 50 / 7.5 + 70 / 7.5, 3: 50 / 7.5 + 1860 / 12,
            4: 50 / 7.5 + 2000 / 12, 5: 181 + 2 / 3}
    hand.update({6: hand[5] + 50 / 7.5, 7: hand[5] + 50 / 7.5 + 80 / 7.5,
                 8: hand[5] + 50 / 7.5 + 1840 / 12, 9: hand[5] + 50 / 7.5 + 2000 / 12})
    assert starts == pytest.approx(hand, abs=1e-9)
    # Cruise levels: 120 m outbound, 130 m inbound.
    assert prof.p0[prof.phase == 2, 2] == pytest.approx([120.0])
    assert prof.p0[prof.phase == 7, 2] == pytest.approx([130.0])


def test_short_trip_peaks_where_climb_and_descent_meet():
    # 100 m with the small UA: climb Δh with 12Δh/7.5 + 12Δh/6 = 100 m, Δh = 27.78 m, peak
    # 77.78 m after 44.44 m; no cruise phase.  T = 2 (50/7.5 + 100/12 + 50/6) = 46.667 s.
    prof = build_straight_profiles((0.0, 0.0), [60.0], [80.0], [0.2], SMALL, CFG)
    dh = 100.0 / (12 * (1 / 7.5 + 1 / 6))
    assert prof.duration[0] == pytest.approx(2 * (50 / 7.5 + 100 / 12 + 50 / 6), abs=1e-9)
    codes = prof.phase[prof.seg_start[0]:prof.seg_end[0]].tolist()
    assert codes == [0, 1, 3, 4, 5, 6, 8, 9]
    peak_out = prof.p0[prof.phase == 3][0]
    assert peak_out[2] == pytest.approx(50 + dh)
    assert np.hypot(*peak_out[:2]) == pytest.approx(12 * dh / 7.5)
    assert prof.p0[prof.phase == 8][0, 2] == pytest.approx(50 + dh)  # inbound peaks alike


def test_bent_polyline_splits_phases_at_the_bend():
    # L-shape 600 m + 800 m: T = 2 (50/7.5 + 1400/12 + 50/6) = 263.333 s; cruise is cut in
    # two at the bend on both legs (outbound at 600 m, inbound at 800 m).
    prof = build_profiles([L_SHAPE], [0.5], SMALL, CFG)
    assert prof.duration[0] == pytest.approx(2 * (50 / 7.5 + 1400 / 12 + 50 / 6), abs=1e-9)
    codes = prof.phase[prof.seg_start[0]:prof.seg_end[0]].tolist()
    assert codes == [0, 1, 2, 2, 3, 4, 5, 6, 7, 7, 8, 9]
    bend_out, bend_in = np.flatnonzero(prof.phase == 2)[1], np.flatnonzero(prof.phase == 7)[1]
    assert prof.p0[bend_out] == pytest.approx([600.0, 0.0, 120.0])
    assert prof.t0[bend_out] == pytest.approx(50 / 7.5 + 600 / 12)
    assert prof.v[bend_out] == pytest.approx([0.0, 12.0, 0.0])
    assert prof.p0[bend_in] == pytest.approx([600.0, 0.0, 130.0])
    assert prof.v[bend_in] == pytest.approx([-12.0, 0.0, 0.0])


def test_climb_straddling_a_bend_keeps_its_vertical_speed():
    prof = build_profiles([EARLY_BEND], [0.5], SMALL, CFG)
    climb = np.flatnonzero(prof.phase == 1)
    assert climb.size == 2
    assert prof.p0[climb[1]] == pytest.approx([50.0, 0.0, 50 + 50 * 7.5 / 12])
    assert prof.v[climb] == pytest.approx(np.array([[12.0, 0.0, 7.5], [0.0, 12.0, 7.5]]))


@pytest.fixture(scope="module")
def mixed():
    """The test paths flown by the small and the large UA."""
    paths = PATHS + PATHS
    ua_type = np.repeat([0, 1], len(PATHS))
    payloads = np.linspace(0.1, 2.2, len(paths))
    prof = build_profiles(paths, payloads, [SMALL, LARGE], CFG, ua_type=ua_type)
    return prof, paths, payloads, [[SMALL, LARGE][j] for j in ua_type]


def test_kernel_matches_slow_reference(mixed):
    prof, paths, payloads, uas = mixed
    gen = np.random.default_rng(1)
    for i, (pl, payload, ua) in enumerate(zip(paths, payloads, uas)):
        for t in gen.uniform(0.0, prof.duration[i], 300):
            got = prof.state_at(i, t)
            want = reference_state(pl, payload, ua, CFG, t)
            assert got == pytest.approx(want, abs=1e-8), (i, t)


def test_position_continuous_and_velocity_changes_only_with_phase(mixed):
    prof = mixed[0]
    for i in range(prof.n_flights):
        s0, s1 = prof.seg_start[i], prof.seg_end[i]
        dt = np.diff(prof.t0[s0:s1])
        assert np.all(dt > 0)
        end_of_previous = prof.p0[s0:s1 - 1] + prof.v[s0:s1 - 1] * dt[:, None]
        np.testing.assert_allclose(prof.p0[s0 + 1:s1], end_of_previous, atol=1e-8)
        v, codes = prof.v[s0:s1], prof.phase[s0:s1]
        same = codes[1:] == codes[:-1]
        # Within a phase (split at a bend) only the heading turns: same vz, same speed.
        np.testing.assert_allclose(v[1:][same, 2], v[:-1][same, 2])
        np.testing.assert_allclose(np.hypot(*v[1:][same, :2].T), np.hypot(*v[:-1][same, :2].T))
        assert np.all(np.any(v[1:][~same] != v[:-1][~same], axis=1))


def test_mass_switches_at_destination_landing(mixed):
    prof, paths, payloads, uas = mixed
    for i, (pl, payload, ua) in enumerate(zip(paths, payloads, uas)):
        before = prof.state_at(i, np.nextafter(prof.t_dest[i], 0.0))
        at = prof.state_at(i, prof.t_dest[i])
        assert before[6] == ua.mass_kg + payload
        assert at[6] == ua.mass_kg
        assert at[:3] == pytest.approx((*pl[-1], 0.0), abs=1e-9)


def test_altitude_non_negative_and_zero_at_start_destination_end(mixed):
    prof, paths = mixed[0], mixed[1]
    for i, pl in enumerate(paths):
        z = [prof.state_at(i, t)[2] for t in np.linspace(0.0, prof.duration[i], 2001)]
        assert min(z) >= -1e-9
        assert max(z) <= CFG.cruise_height_m + CFG.inbound_extra_height_m + 1e-9
        for t, xy in ((0.0, pl[0]), (prof.t_dest[i], pl[-1]), (prof.duration[i], pl[0])):
            assert prof.state_at(i, t)[:3] == pytest.approx((*xy, 0.0), abs=1e-9)


def test_horizontal_distance_is_twice_the_path_length(mixed):
    prof, paths = mixed[0], mixed[1]
    for i, pl in enumerate(paths):
        s0, s1 = prof.seg_start[i], prof.seg_end[i]
        dt = np.diff(np.r_[prof.t0[s0:s1], prof.duration[i]])
        flown = np.sum(np.hypot(prof.v[s0:s1, 0], prof.v[s0:s1, 1]) * dt)
        assert flown == pytest.approx(2 * _length(pl), rel=1e-12)


def test_straight_fast_path_equals_polyline_path():
    gen = np.random.default_rng(2)
    dx, dy = gen.uniform(-3000, 3000, 50), gen.uniform(-3000, 3000, 50)
    payloads = gen.uniform(0.1, 1.0, 50)
    hub = (84500.0, 446500.0)
    fast = build_straight_profiles(hub, hub[0] + dx, hub[1] + dy, payloads, SMALL, CFG)
    slow = build_profiles([np.array([hub, (hub[0] + a, hub[1] + b)]) for a, b in zip(dx, dy)],
                          payloads, [SMALL], CFG)
    for name in ("t0", "p0", "v", "mass", "phase", "seg_start", "seg_end", "duration", "t_dest"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)


def test_destination_at_the_hub_is_a_hover_up_and_down():
    prof = build_straight_profiles((0.0, 0.0), [0.0], [0.0], [1.0], SMALL, CFG)
    assert prof.phase.tolist() == [0, 4, 5, 9]
    assert prof.duration[0] == pytest.approx(2 * (50 / 7.5 + 50 / 6))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(polylines=[np.array([[0.0, 0.0]])]), "polylines"),
        (dict(payloads=[-1.0]), "payloads"),
        (dict(ua_params=[SMALL, LARGE], ua_type=[2]), "ua_type"),
        (dict(ua_params=[SMALL, LARGE]), "ua_type"),
        (dict(ua_params=replace(SMALL, cruise_speed_ms=0)), "cruise_speed_ms"),
        (dict(heights=replace(CFG, hover_height_m=200)), "heights"),
    ],
)
def test_bad_input_is_rejected(kwargs, match):
    args = dict(polylines=[STRAIGHT], payloads=[0.5], ua_params=SMALL, heights=CFG)
    with pytest.raises(ValueError, match=match):
        build_profiles(**{**args, **kwargs})


def test_state_at_a_segment_start_is_the_later_segment(mixed):
    """At the start time of segment k the state is segment k's: its position, velocity and mass
    (docs/model.md §2: at a boundary the later segment applies)."""
    prof = mixed[0]
    for i in range(prof.n_flights):
        for k in range(prof.seg_start[i] + 1, prof.seg_end[i]):
            if prof.t0[k] == prof.t0[k - 1]:
                continue  # a zero-length segment: the last one starting there applies
            st = prof.state_at(i, prof.t0[k])
            assert st[3:6] == tuple(prof.v[k]) and st[6] == prof.mass[k]
            assert st[:3] == tuple(prof.p0[k])


def test_state_at_a_segment_start_is_the_later_segment_on_a_long_polyline():
    """The same on a flight of more segments than the linear search takes (a 14-vertex zigzag
    each way): the binary search of profile._segment_of also picks the later segment."""
    from uastpr.physics.profile import _LINEAR_SEARCH_MAX

    zigzag = np.array([[300.0 * k, 200.0 * (k % 2)] for k in range(14)])
    prof = build_profiles(polylines=[zigzag], payloads=[0.5], ua_params=SMALL, heights=CFG)
    s0, s1 = prof.seg_start[0], prof.seg_end[0]
    assert s1 - s0 > _LINEAR_SEARCH_MAX
    for k in range(s0 + 1, s1):
        if prof.t0[k] == prof.t0[k - 1]:
            continue
        st = prof.state_at(0, prof.t0[k])
        assert st[3:6] == tuple(prof.v[k]) and st[6] == prof.mass[k], k
        assert st[:3] == tuple(prof.p0[k])
