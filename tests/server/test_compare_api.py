"""``GET /api/runs/compare`` over real HTTP: finished runs side by side (trajectory, score over time,
checkpoint times, interventions, recoveries), and a 4xx that names the problem for bad id lists."""

from __future__ import annotations

import pytest

from backend.services.compare import MAX_COMPARE
from tests.server.conftest import LiveServer, short_mission_yaml
from tests.server.seed_runs import SeedRun, seed_run


@pytest.fixture
def seeded(fresh_server: LiveServer) -> tuple[LiveServer, dict, int, int]:
    """Two runs of one mission: A reaches both checkpoints cleanly; B reaches one, with an intervention,
    two recoveries (one failed) and a collision-guard stop."""
    srv = fresh_server
    m = srv.upload("cmp.yaml", short_mission_yaml("cmp", ahead_m=(10.0, 40.0), radius_m=5.0)).json()
    a = seed_run(srv.app.state.engine, m, SeedRun(reached_s=[12.0, 41.5], elapsed_s=42.0))
    b = seed_run(
        srv.app.state.engine,
        m,
        SeedRun(
            reached_s=[20.0],
            elapsed_s=90.0,
            interventions=[(30.0, 15.0)],
            recoveries=[(50.0, True), (70.0, False)],
            guard_stops=[48.0],
            offset_m=3.0,
            strategy="no_fusion",
            control="stop-and-go",
            status="stopped",
        ),
    )
    return srv, m, a, b


def test_two_runs_side_by_side(seeded):
    srv, m, a, b = seeded
    r = srv.get("/api/runs/compare", params={"ids": f"{a},{b}"})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["same_mission"] is True and body["frame_mission_id"] == m["id"] and body["max_runs"] == MAX_COMPARE
    assert [x["id"] for x in body["missions"]] == [m["id"]]
    assert body["missions"][0]["checkpoints_enu"] == m["checkpoints_enu"]
    ra, rb = body["runs"]
    assert (ra["run_id"], rb["run_id"]) == (a, b)
    assert ra["run"]["strategy"] == "fusion" and rb["run"]["strategy"] == "no_fusion"
    assert rb["run"]["control"] == "stop-and-go" and rb["run"]["perception"] == "classical"

    assert ra["checkpoint_times_s"] == [12.0, 41.5] and rb["checkpoint_times_s"] == [20.0, None]
    assert ra["duration_s"] == 42.0 and rb["duration_s"] == 90.0
    # the path: 8 m to the first checkpoint and 30 m on to the second (A drives it straight)
    assert ra["distance_m"] == pytest.approx(38.0, abs=0.5)
    assert 0 < rb["distance_m"] < ra["distance_m"]
    assert all(len(p) == 3 for p in ra["trajectory"]) and len(ra["trajectory"]) == 120

    # the score over time: a step at every checkpoint and intervention, ending at the stored score
    stored_a = srv.get(f"/api/runs/{a}/score").json()["score"]
    stored_b = srv.get(f"/api/runs/{b}/score").json()["score"]
    assert ra["final_score"] == pytest.approx(stored_a) and rb["final_score"] == pytest.approx(stored_b)
    ta = ra["score_timeline"]
    assert ta[0] == [0.0, 0.0] and ta[-1] == [42.0, pytest.approx(stored_a)]
    assert [t for t, _ in ta] == sorted(t for t, _ in ta)
    assert [p[1] for p in ta] == sorted(p[1] for p in ta)  # no penalty: it only rises
    assert {t for t, _ in ta} >= {0.0, 12.0, 41.5, 42.0}
    tb = dict((t, v) for t, v in rb["score_timeline"])
    assert tb[20.0] > 0 and tb[30.0] < tb[20.0]  # the intervention's penalty at 30 s
    assert ra["max_score"] == rb["max_score"] == 2.0

    assert ra["interventions"] == {"count": 0, "total_s": 0.0, "items": []}
    ivb = rb["interventions"]
    assert ivb["count"] == 1 and ivb["total_s"] == 15.0
    assert ivb["items"][0]["t_s"] == 30.0 and ivb["items"][0]["reason"] == "stuck on a kerb"
    assert rb["recoveries"]["count"] == 2 and rb["recoveries"]["succeeded"] == 1
    assert [x["ok"] for x in rb["recoveries"]["items"]] == [True, False]
    assert rb["collision_guard_stops"] == {"count": 1, "t_s": [48.0]}
    assert ra["recoveries"]["count"] == 0 and ra["collision_guard_stops"]["count"] == 0

    # the same with repeated parameters, in the order asked
    again = srv.get("/api/runs/compare", params={"ids": [b, a]}).json()
    assert [x["run_id"] for x in again["runs"]] == [b, a]


def test_runs_of_different_missions_share_one_frame(seeded):
    srv, m, a, _ = seeded
    other = srv.upload("other.yaml", short_mission_yaml("other", ahead_m=(20.0, 50.0), radius_m=5.0)).json()
    c = seed_run(srv.app.state.engine, other, SeedRun(reached_s=[25.0], elapsed_s=30.0))
    body = srv.get("/api/runs/compare", params={"ids": f"{a},{c}"}).json()
    assert body["same_mission"] is False and [x["id"] for x in body["missions"]] == [m["id"], other["id"]]
    # both missions are on the same scenario (one origin), so run C's points stay where they are
    want = srv.get(f"/api/runs/{c}/trajectory").json()["points"][0]
    assert body["runs"][1]["trajectory"][0][1:] == pytest.approx(want[1:3], abs=0.01)
    assert body["runs"][1]["checkpoint_times_s"] == [25.0, None]


@pytest.mark.parametrize(
    ("params", "code", "needle"),
    [
        ({}, 422, "two or more"),
        ({"ids": "1"}, 422, "two or more"),
        ({"ids": "1,1"}, 422, "listed twice"),
        ({"ids": "1,x"}, 422, "not a run id"),
        ({"ids": "1,-2"}, 422, "not a run id"),
        ({"ids": "1,99999999999999999999999"}, 422, "not a run id"),
        ({"ids": ",".join(str(i) for i in range(1, MAX_COMPARE + 2))}, 422, f"at most {MAX_COMPARE}"),
        ({"ids": "1,424242"}, 404, "run 424242 not found"),
        ({"ids": "424242,1,434343"}, 404, "runs 424242, 434343 not found"),
    ],
)
def test_bad_id_lists_are_refused_naming_the_problem(seeded, params, code, needle):
    srv = seeded[0]
    r = srv.get("/api/runs/compare", params=params)
    assert r.status_code == code, r.text
    assert needle in r.json()["detail"], r.text
