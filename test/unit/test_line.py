"""Trains on a line of sections (issue 24): occupancy, passages, routing; no ROS."""
import pytest
from trb_ros.line import (LineError, LineIndex, PositionReport, SectionOccupancy, Span)

SPAN = Span('bridge_a', 1000.0, 1030.0)         # a 30 m span at chainage 1 km
TRAIN_M = 17.5                                    # the default coach's first to last wheelset


def section(**kw):
    return SectionOccupancy(SPAN, TRAIN_M, speed_tolerance_mps=kw.get('tol', 0.05),
                            position_timeout_s=kw.get('timeout', 5.0))


def report(x, v, t, train='T1', received=None):
    return PositionReport(train_id=train, chainage_m=x, speed_mps=v, stamp_s=t,
                          received_s=t if received is None else received)


def run(occ, train, x0, v, t0=0.0, dt=0.1, steps=400, speeds=None):
    """Drive one train at a steady speed (or a speed per step); return the events."""
    out, x, t = [], x0, t0
    for k in range(steps):
        vk = speeds[k] if speeds else v
        ev, p = occ.update(report(x, vk, t, train))
        if ev:
            out.append((ev, round(x, 3), p))
        x += vk * dt
        t += dt
    return out


def test_one_train_heading_up_the_line_enters_once_and_leaves_complete():
    occ = section()
    events = run(occ, 'T1', 950.0, 20.0)
    kinds = [e for e, _, _ in events]
    assert kinds[0] == 'enter' and kinds[-1] == 'exit' and kinds.count('enter') == 1
    assert set(kinds[1:-1]) == {'on'}                  # a steady speed: nothing to recompute
    assert events[0][1] == pytest.approx(1000.0)       # the leading wheelset at the span
    x_exit = events[-1][1]
    assert x_exit - TRAIN_M > SPAN.end_m >= x_exit - TRAIN_M - 20.0 * 0.1   # rear just past
    p = events[-1][2]
    assert p.complete is True and p.direction == 1
    assert p.speed_min_mps == p.speed_max_mps == p.speed_mean_mps == 20.0
    assert p.entry_stamp_s == pytest.approx(2.5) and p.exit_stamp_s > p.entry_stamp_s
    assert occ.trains == {}


def test_a_train_heading_down_the_line_occupies_the_span_from_its_other_end():
    occ = section()
    events = run(occ, 'T2', 1080.0, -15.0)
    assert events[0][0] == 'enter' and 1030.0 - 1.5 < events[0][1] <= 1030.0   # 1.5 m a step
    p = events[-1][2]
    assert events[-1][0] == 'exit' and p.complete is True and p.direction == -1
    assert events[-1][1] + TRAIN_M < SPAN.start_m


def test_a_speed_change_beyond_the_tolerance_recomputes_while_on():
    occ = section(tol=0.5)
    speeds = [20.0] * 10 + [18.0] * 10 + [18.2] * 380      # slows by 2 m/s on it, then 0.2
    events = run(occ, 'T1', 995.0, None, speeds=speeds)
    assert [e for e, _, _ in events].count('speed') == 1
    p = events[-1][2]
    assert p.speed_min_mps == 18.0 and p.speed_max_mps == 20.0
    assert 18.0 < p.speed_mean_mps < 20.0


def test_two_trains_on_one_span_have_a_passage_each():
    occ = section()
    out = []
    for k in range(200):            # T1 up the line, T2 down it, both on the span at k ~ 40
        t = 0.1 * k
        for train, x in (('T1', 975.0 + 20.0 * t), ('T2', 1060.0 - 15.0 * t)):
            ev, p = occ.update(report(x, 20.0 if train == 'T1' else -15.0, t, train))
            if ev in ('enter', 'exit'):
                out.append((ev, train, len(occ.trains), p))
    assert [(e, tr) for e, tr, _, _ in out][:2] == [('enter', 'T1'), ('enter', 'T2')]
    assert max(n for _, _, n, _ in out) == 2                    # both on at once
    exits = {tr: p for e, tr, _, p in out if e == 'exit'}
    assert set(exits) == {'T1', 'T2'} and all(p.complete for p in exits.values())
    assert exits['T1'].direction == 1 and exits['T2'].direction == -1


def test_a_train_that_stops_on_the_span_stays_on_and_keeps_its_direction():
    occ = section()
    speeds = [10.0] * 40 + [0.0] * 100 + [10.0] * 300          # stops with its front at 1010 m
    events = run(occ, 'T1', 970.0, None, speeds=speeds)
    kinds = [e for e, _, _ in events]
    assert kinds.count('enter') == 1 and kinds.count('exit') == 1
    assert kinds.count('speed') == 2                             # to 0 and back to 10
    p = events[-1][2]
    assert p.complete is True and p.direction == 1 and p.speed_min_mps == 0.0


def test_a_silent_position_feed_closes_the_passage_as_incomplete():
    occ = section(timeout=3.0)
    assert occ.update(report(1005.0, 20.0, 10.0))[0] == 'enter'
    assert occ.expire(12.9) == []
    (p,) = occ.expire(13.0)
    assert p.complete is False and p.exit_stamp_s == 10.0
    assert occ.trains == {}
    assert occ.update(report(1006.0, 20.0, 20.0))[0] == 'enter'     # heard again: a new one


def test_a_position_that_jumps_back_out_of_the_entry_end_closes_it_incomplete():
    occ = section()
    assert occ.update(report(1010.0, 20.0, 0.0))[0] == 'enter'
    ev, p = occ.update(report(900.0, 20.0, 0.1))               # 110 m back: off the span
    assert ev == 'exit' and p.complete is False
    ev, p = occ.update(report(1005.0, 20.0, 0.2))
    assert ev == 'enter'                                       # and back on: a new passage


@pytest.mark.parametrize('spans, match', [
    ([Span('a', 0.0, 30.0), Span('b', 29.0, 59.0)],
     r'sections a \(0-30 m\) and b \(29-59 m\) overlap; allowed: spans that do not overlap'),
    ([Span('a', 0.0, 0.0)], 'section a: span 0 to 0 m; allowed: a finite chainage and a '
     'positive bridge.span_m'),
    ([Span('a', float('nan'), 30.0)], 'section a: span nan to 30 m'),
])
def test_a_bad_line_is_refused_in_one_line(spans, match):
    with pytest.raises(LineError, match=match):
        LineIndex(spans)


@pytest.mark.parametrize('n', [20, 100, 200])
def test_routing_a_position_visits_the_spans_it_touches_not_the_line(n):
    # a counting test, not a timing: spans of 30 m every 35 m; a train over two of them
    index = LineIndex([Span(f's{i}', 35.0 * i, 35.0 * i + 30.0) for i in range(n)])
    for k in range(100):
        front = 35.0 * 10 + 0.3 * k                     # its 17.5 m over s9 and s10
        touched = index.touching(front - TRAIN_M, front)
        assert [s.name for s in touched] in (['s9', 's10'], ['s10'], ['s9'])
    assert index.visited <= 3 * 100                    # the same for 20, 100 or 200 sections
