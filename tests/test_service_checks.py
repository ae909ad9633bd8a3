"""The API checks each distinct mechanism once (service.checks): a resubmission costs a hash,
concurrent submissions of a new one share one check, and a bad mechanism's 422 still names the
field."""

from __future__ import annotations

import asyncio
import threading
from concurrent.futures import ThreadPoolExecutor

import httpx
from service_support import mechanism, served

from service.app import create_app
from service.checks import MechanismChecks, canonical_hash


def test_a_resubmitted_mechanism_is_checked_once(client):
    checks = client.app.state.checks
    mech = mechanism("fourbar")
    reordered = dict(reversed(list(mech.items())))
    for body in (mech, mech, reordered):
        assert client.post("/v1/jobs", json={"mechanism": body}).status_code == 202
    assert checks.computed == 1
    job_id = client.post("/v1/jobs", json={"mechanism": mech}).json()["id"]
    assert client.get(f"/v1/jobs/{job_id}").json()["mechanism"] == "fourbar"


def test_a_kept_error_still_names_the_field(client):
    checks = client.app.state.checks
    bad = mechanism("fourbar")
    bad["equations"][1] = "2*sin(t1) + w"
    for _ in range(2):
        response = client.post("/v1/jobs", json={"mechanism": bad})
        assert response.status_code == 422
        [error] = response.json()["detail"]
        assert error["loc"] == ["body", "mechanism", "equations", 1]
        assert "unknown name 'w'" in error["msg"]
    assert checks.computed == 1


def test_equal_numbers_of_other_types_are_other_mechanisms():
    mech = mechanism("fourbar")
    assert canonical_hash(mech) == canonical_hash(dict(reversed(list(mech.items()))))
    as_float = {**mech, "variables": [{**mech["variables"][0], "range": [-1.0, 1.0]},
                                      *mech["variables"][1:]]}
    as_int = {**mech, "variables": [{**mech["variables"][0], "range": [-1, 1]},
                                    *mech["variables"][1:]]}
    assert canonical_hash(as_float) != canonical_hash(as_int)


def test_the_oldest_outcome_is_dropped_beyond_the_bound():
    checks = MechanismChecks("singular", size=2)
    mechs = [{**mechanism("fourbar"), "name": f"m{k}"} for k in range(3)]
    for mech in (*mechs, mechs[2], mechs[1], mechs[0]):  # m0 was dropped when m2 came in
        key, outcome = checks.cached(mech)
        if outcome is None:
            outcome = checks.compute(key, mech)
        assert outcome == mech["name"]
    assert checks.computed == 4


def test_threads_checking_one_new_mechanism_share_one_check():
    checks = MechanismChecks("singular")
    mech = mechanism("planar_2dof")
    key, _ = checks.cached(mech)
    start = threading.Barrier(8)

    def check() -> str:
        """Wait for the others, then ask for the outcome."""
        start.wait()
        return checks.compute(key, mech)

    with ThreadPoolExecutor(8) as pool:
        outcomes = list(pool.map(lambda _: check(), range(8)))
    assert outcomes == ["planar-2dof"] * 8
    assert checks.computed == 1


def test_a_burst_of_one_new_mechanism_is_checked_once(service_settings):
    app = create_app(service_settings)
    body = {"mechanism": mechanism("planar_2dof"), "options": {"sigma": 0.3}}

    async def burst(url: str) -> list[int]:
        """20 concurrent POSTs, one connection each; their statuses."""
        async with httpx.AsyncClient(base_url=url, timeout=60.0) as http:
            answers = await asyncio.gather(*(http.post("/v1/jobs", json=body)
                                             for _ in range(20)))
        return [answer.status_code for answer in answers]

    with served(app) as url:
        assert asyncio.run(burst(url)) == [202] * 20
    assert app.state.checks.computed == 1
