"""The service takes the linkage format like the equation format (issue 13)."""

from __future__ import annotations

from service_support import mechanism

from service.models import FIVEBAR_LINKAGE
from solver.model import load_mechanism


def test_a_linkage_job_is_accepted(client):
    response = client.post("/v1/jobs", json={"mechanism": FIVEBAR_LINKAGE,
                                             "options": {"sigma": 0.5, "max_boxes": 20}})
    assert response.status_code == 202, response.text
    assert client.get(response.headers["location"]).json()["mechanism"] == "fivebar"


def test_a_bad_linkage_is_422_naming_the_field(client):
    bad = {**FIVEBAR_LINKAGE, "joints": [*FIVEBAR_LINKAGE["joints"][:4],
                                         {**FIVEBAR_LINKAGE["joints"][4], "bodies": ["dist1",
                                                                                     "distal2"]}]}
    response = client.post("/v1/jobs", json={"mechanism": bad})
    assert response.status_code == 422
    [error] = response.json()["detail"]
    assert error["loc"] == ["body", "mechanism", "joints", 4, "bodies", 1]
    assert "unknown body 'distal2'" in error["msg"]


def test_the_openapi_example_is_the_five_bar_of_the_examples():
    example = {key: value for key, value in mechanism("linkages/fivebar").items()
               if key != "description"}
    assert example == FIVEBAR_LINKAGE
    assert load_mechanism(FIVEBAR_LINKAGE).name == "fivebar"
