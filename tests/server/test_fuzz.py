"""Property-based API fuzzing with schemathesis over the served OpenAPI schema: no request, well-formed
(positive) or malformed (negative), gives a 500. With the token, so the fuzzer gets past auth; POST
/api/runs is pointed at a mission that does not exist so that fuzzing starts no simulator run."""

from __future__ import annotations

import os
from collections.abc import Iterator

import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis.errors import Unsatisfiable
from schemathesis import GenerationMode
from schemathesis.checks import not_a_server_error

from tests.server.conftest import AUTH, LiveServer, serve, settings_for, short_mission_yaml

#: examples per operation and mode; GENIE_FUZZ_EXAMPLES=200 for a deeper run
EXAMPLES = int(os.environ.get("GENIE_FUZZ_EXAMPLES", "30"))
MISSING_MISSION = 2_000_000_000


@pytest.fixture(scope="module")
def fuzz_server(tmp_path_factory) -> Iterator[LiveServer]:
    """A server of its own (the fuzzer deletes and uploads missions), a small upload limit, no simulator."""
    with serve(settings_for(tmp_path_factory.mktemp("fuzz"), max_upload_bytes=4096), start_simulator=False) as srv:
        for i in range(3):  # ids 1..3 exist, so fuzzed ids hit real rows too
            assert srv.upload(f"seed{i}.yaml", short_mission_yaml(f"seed{i}")).status_code == 201
        yield srv


@pytest.fixture(scope="module")
def api_schema(fuzz_server: LiveServer):
    schema = schemathesis.openapi.from_url(f"{fuzz_server.url}/api/openapi.json")
    return schema


def _no_runs(case) -> None:  # type: ignore[no-untyped-def]
    body = case.body
    if case.method.upper() == "POST" and case.path == "/api/runs" and isinstance(body, dict):
        mid = body.get("mission_id")
        if isinstance(mid, int) and not isinstance(mid, bool):
            body["mission_id"] = MISSING_MISSION


def _fuzz_operation(operation, mode: GenerationMode, base_url: str) -> tuple[list[str], list[int]]:  # type: ignore[no-untyped-def]
    failures: list[str] = []
    statuses: list[int] = []

    @settings(
        max_examples=EXAMPLES,
        deadline=None,
        database=None,
        derandomize=True,
        suppress_health_check=list(HealthCheck),
    )
    @given(case=operation.as_strategy(generation_mode=mode))
    def fuzz(case) -> None:  # type: ignore[no-untyped-def]
        _no_runs(case)
        try:
            response = case.call(base_url=base_url, headers=AUTH, timeout=30)
        except Exception as exc:  # a dropped connection is as bad as a 500
            failures.append(f"{operation.label}: {type(exc).__name__}: {exc}")
            return
        statuses.append(response.status_code)
        try:
            case.validate_response(response, checks=[not_a_server_error])
        except (Exception, BaseExceptionGroup) as exc:  # schemathesis raises a FailureGroup
            failures.append(f"{operation.label}: {response.status_code}: {str(exc)[:500]}")

    try:
        fuzz()
    except Unsatisfiable:  # negative mode on an operation with no inputs to break (GET /api/health)
        assert mode == GenerationMode.NEGATIVE, operation.label
    return failures, statuses


@pytest.mark.slow
@pytest.mark.parametrize("mode", [GenerationMode.POSITIVE, GenerationMode.NEGATIVE], ids=["positive", "negative"])
def test_no_request_gives_a_server_error(fuzz_server: LiveServer, api_schema, mode):
    operations = [r.ok() for r in api_schema.get_all_operations()]
    labels = {op.label for op in operations}
    # the whole API is fuzzed (the schema hides nothing that should be there)
    for want in ("POST /api/missions", "POST /api/runs", "POST /api/runs/{run_id}/teleop", "GET /api/runs/{run_id}"):
        assert want in labels, labels
    assert len(operations) >= 20, labels
    failures: list[str] = []
    statuses: list[int] = []
    for op in operations:
        f, st = _fuzz_operation(op, mode, fuzz_server.url)
        failures += f
        statuses += st
    assert not failures, "\n".join(sorted(set(failures))[:30])
    assert len(statuses) >= 5 * len(operations), len(statuses)  # it really sent requests
    if mode == GenerationMode.NEGATIVE:  # malformed requests are refused, not served
        assert sum(400 <= s < 500 for s in statuses) > 0.5 * len(statuses), sorted(set(statuses))
    else:
        assert any(200 <= s < 300 for s in statuses), sorted(set(statuses))
    # fuzzing started nothing and the server still answers
    assert fuzz_server.get("/api/runs").json() == []
    assert fuzz_server.get("/api/health").json()["status"] == "ok"


def test_the_fuzzer_would_see_a_500(fuzz_server: LiveServer, api_schema):
    """The check is live: a response with status 500 fails ``not_a_server_error``."""
    op = next(r.ok() for r in api_schema.get_all_operations() if r.ok().label == "GET /api/health")
    case = op.Case()
    ok = case.call(base_url=fuzz_server.url)
    assert case.validate_response(ok, checks=[not_a_server_error]) is None
    fake = schemathesis.Response(
        status_code=500,
        headers={"content-type": ["text/plain"]},
        content=b"Internal Server Error",
        request=ok.request,
        elapsed=0.01,
        verify=True,
    )
    with pytest.raises(BaseExceptionGroup) as failed:
        case.validate_response(fake, checks=[not_a_server_error])
    assert [type(e).__name__ for e in failed.value.exceptions] == ["ServerError"]


@pytest.mark.parametrize(
    ("method", "path", "kw"),
    [
        ("GET", "/api/runs/1180591620717411303424", {}),
        ("GET", "/api/missions/1180591620717411303424/file", {}),
        ("DELETE", "/api/missions/1180591620717411303424", {}),
        ("POST", "/api/runs", {"json": {"mission_id": 2**70}}),
        ("GET", "/api/runs", {"params": {"mission_id": 2**64}}),
        ("POST", "/api/runs/99999999999999999999/teleop", {"json": {"linear": 0, "angular": 0}}),
        ("POST", "/api/runs", {"content": b"\xff\xfe{", "headers": {"content-type": "application/json"}}),
        ("POST", "/api/runs", {"content": b'{"mission_id": 1e999}', "headers": {"content-type": "application/json"}}),
        ("POST", "/api/runs/1/teleop", {"content": b'{"linear": NaN, "angular": 0}'}),
        ("POST", "/api/missions", {"content": b"x" * 100, "headers": {"content-type": "multipart/form-data"}}),
        ("GET", "/api/runs/1/events", {"params": {"after": -1}}),
        ("GET", "/api/runs", {"params": {"limit": 0}}),
    ],
)
def test_out_of_range_and_malformed_inputs_are_4xx(fuzz_server: LiveServer, method, path, kw):
    headers = {**AUTH, **kw.pop("headers", {})}
    r = httpx.request(method, f"{fuzz_server.url}{path}", headers=headers, timeout=30, **kw)
    assert 400 <= r.status_code < 500, (r.status_code, r.text)
    assert isinstance(r.json()["detail"], str) and r.json()["detail"]
