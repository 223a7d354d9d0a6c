"""Every operation of the live server's OpenAPI, fuzzed from its own schema by Schemathesis: no
response is a 5xx, every response with a declared schema matches it (and its content type), and the
server answers normally afterwards. Endpoints added later are fuzzed without a test of their own:
the operations are read from the app's OpenAPI at collection, the cases from the live server's.

Bounded: FUZZ_EXAMPLES valid-by-schema and as many invalid generated cases per operation
(TOUCHLINE_FUZZ_EXAMPLES overrides, e.g. 200 for a long run). A real `touchline serve` (scene
`single`), its motions and walk presets in a temporary folder."""
import json
import os
import zlib

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis.errors import Unsatisfiable
from schemathesis import GenerationMode
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import content_type_conformance, response_schema_conformance

from server.app import create_app
from server.models import MAX_STEP_TICKS
from tests.server.live import Serve

FUZZ_EXAMPLES = int(os.environ.get("TOUCHLINE_FUZZ_EXAMPLES", "20"))
ROBOT = "blue1"  # the scene's one robot: half the cases name it, so the endpoints go past their 404
CHECKS = [not_a_server_error, response_schema_conformance, content_type_conformance]
OPERATIONS = [(m.upper(), p) for p, ops in create_app().openapi()["paths"].items() for m in ops]


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    s = Serve(tmp_path_factory.mktemp("fuzz"), scene="single")
    yield s
    s.stop()


@pytest.fixture(scope="module")
def api_schema(live):
    return schemathesis.openapi.from_url(live.url + "/openapi.json")


def test_the_fuzzer_sees_every_operation(api_schema):
    live_ops = {(op.ok().method.upper(), op.ok().path) for op in api_schema.get_all_operations()}
    assert live_ops == set(OPERATIONS)


@pytest.mark.parametrize("mode", [GenerationMode.POSITIVE, GenerationMode.NEGATIVE], ids=["valid", "invalid"])
@pytest.mark.parametrize("method,path", OPERATIONS, ids=[f"{m} {p}" for m, p in OPERATIONS])
def test_operation(method, path, mode, live, api_schema):
    operation = api_schema[path][method]

    @given(case=operation.as_strategy(generation_mode=mode))
    @settings(max_examples=FUZZ_EXAMPLES, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    def run(case):
        params = case.path_parameters or {}
        for key in ("robot_id", "robot"):
            if key in params and zlib.crc32(repr(sorted(map(str, params.items()))).encode()) % 2:
                params[key] = ROBOT
        body = case.body
        if path == "/api/sim/step" and isinstance(body, dict) and type(body.get("ticks")) is int \
                and 1000 < body["ticks"] <= MAX_STEP_TICKS:
            body["ticks"] = 1000  # a valid step of up to a minute of game takes a while by design: time, not a fault
        case.call_and_validate(base_url=live.url, checks=CHECKS, timeout=60)

    try:
        run()
    except Unsatisfiable:
        assert mode == GenerationMode.NEGATIVE  # no parameters and no body: nothing can be invalid
    assert live.proc.poll() is None, live.output[-3000:]


def test_server_healthy_afterwards(live):
    """Collected after the fuzzing: the server answers, no traceback in its output, its robot steps."""
    status = json.loads(live.get("/api/sim"))
    assert status["scene"] in ("single", "default", "dim", "vision") and status["robots"]
    assert live.proc.poll() is None
    assert "Traceback" not in live.output, live.output[-4000:]
