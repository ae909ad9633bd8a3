"""A 240-request bad-input battery against a running API: count 5xx (goal 0) and check that
every 4xx answer is JSON whose ``detail`` says what is wrong, a 422 naming the field.

    python bench/bench_bad_input.py                       # a private stack, with a token
    python bench/bench_bad_input.py --url http://127.0.0.1:8000 --token T   # a running API

The requests are built in bench/bad_inputs.py: malformed JSON, wrong types, missing fields,
NaN/+-Infinity (and 1e999) in every float place of the options and of both mechanism formats,
out-of-bounds sigma, limits and ranges, bad equations, unknown fields, bad linkage documents,
bad job ids (with ``:`` sub-key suffixes of a real job) and query parameters, oversized bodies
and bad tokens. All go over one keep-alive connection, so a reset shows as an error. Every job
a request created is cancelled and removed at the end. Prints a Markdown summary, then every
request that failed a check (its method, path, status and the first bytes of body and answer).
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from collections import Counter
from pathlib import Path

import httpx
from bad_inputs import FOURBAR, Request, battery
from stack import SINGMAP, Stack, commit, exit_on_sigterm, submit

TOKEN = "bad-input-battery-token"


def verdict(request: Request, answer: httpx.Response) -> str:
    """``ok``, or what is wrong with the answer to a bad request."""
    if answer.status_code >= 500:
        return "5xx"
    if answer.status_code not in request.expect:
        return f"unexpected {answer.status_code} (wanted {request.expect})"
    if answer.status_code < 400:
        return "ok"
    try:
        detail = answer.json()["detail"]
    except (ValueError, KeyError, TypeError):
        return "4xx without a JSON detail"
    if answer.status_code != 422:
        return "ok" if isinstance(detail, str) and detail else "4xx with an empty detail"
    if not isinstance(detail, list) or not all(isinstance(e, dict) and e.get("loc")
                                               for e in detail):
        return "422 without a location"
    places = [".".join(str(part) for part in e["loc"]) for e in detail]
    if request.names and not any(request.names in place for place in places):
        return f"422 names {places[:3]}, not {request.names!r}"
    return "ok"


def send(client: httpx.Client, request: Request, token: str | None) -> httpx.Response:
    """Send one request with the server's token unless it brings its own headers."""
    headers = {"content-type": "application/json"} if request.body is not None else {}
    if request.auth and token:
        headers["authorization"] = f"Bearer {token}"
    headers.update(request.headers)
    return client.request(request.method, request.path, content=request.body, headers=headers)


def run(url: str, token: str | None) -> tuple[list[tuple[Request, str, str]], int]:
    """Send the battery; each request with its verdict and the start of the answer, and how
    many jobs the battery created (all removed again)."""
    headers = {"authorization": f"Bearer {token}"} if token else {}
    results: list[tuple[Request, str, str]] = []
    created: list[str] = []
    with httpx.Client(base_url=url, headers=headers, timeout=120.0) as client:
        job_id = submit(client, FOURBAR, sigma=0.3)
        created.append(job_id)
    with httpx.Client(base_url=url, timeout=120.0) as client:
        for request in battery(job_id, token or ""):
            try:
                answer = send(client, request, token)
            except httpx.HTTPError as err:
                results.append((request, f"transport error: {type(err).__name__}", str(err)))
                client = httpx.Client(base_url=url, timeout=120.0)  # the old one was reset
                continue
            results.append((request, verdict(request, answer),
                            f"{answer.status_code} {answer.text[:300]}"))
            if answer.status_code == 202:
                created.append(answer.json()["id"])
    with httpx.Client(base_url=url, headers=headers, timeout=120.0) as client:
        for job in created:
            for _ in range(2):  # cancel, then remove the ended job
                client.delete(f"/v1/jobs/{job}")
    return results, len(created) - 1


def report(results: list[tuple[Request, str, str]], accepted: int) -> None:
    """Print the summary table and the failing requests."""
    groups: dict[str, Counter] = {}
    for request, outcome, _ in results:
        group = groups.setdefault(request.name.split(":")[0], Counter())
        group["requests"] += 1
        group["5xx" if outcome == "5xx" or outcome.startswith("transport") else
              "ok" if outcome == "ok" else "other"] += 1
    print("| group | requests | 5xx or reset | other check failed | ok |")
    print("|---|---|---|---|---|")
    for name, c in groups.items():
        print(f"| {name} | {c['requests']} | {c['5xx']} | {c['other']} | {c['ok']} |")
    total = sum(groups.values(), Counter())
    print(f"| all | {total['requests']} | {total['5xx']} | {total['other']} | {total['ok']} |")
    print(f"\n{accepted} bad request(s) were accepted (202) and their jobs removed.")
    failing = [(r, o, a) for r, o, a in results if o != "ok"]
    if failing:
        print("\n| request | method path | body (start) | check | answer (start) |")
        print("|---|---|---|---|---|")
    for request, outcome, answer in failing:
        body = (request.body or b"")[:120].decode(errors="replace")
        cells = [request.name, f"{request.method} {request.path[:80]}", body, outcome,
                 answer[:200]]
        print("| " + " | ".join(json.dumps(c)[1:-1].replace("|", "\\|") for c in cells) + " |")


def main() -> None:
    """Run the battery against ``--url`` or a private stack, and print the report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", help="a running API (default: start a private stack)")
    parser.add_argument("--token", help="its bearer token (a private stack has one)")
    args = parser.parse_args()
    exit_on_sigterm()
    print(f"commit {commit()}, {os.cpu_count()} cores, `{' '.join(SINGMAP)}`\n")
    if args.url:
        report(*run(args.url, args.token))
        return
    with tempfile.TemporaryDirectory() as tmp, Stack(Path(tmp), 0, token=TOKEN) as stack:
        report(*run(stack.url, TOKEN))


if __name__ == "__main__":
    main()
