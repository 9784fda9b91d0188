"""The API contract test: Schemathesis against the real server, reading only its OpenAPI document.

Run by `cargo xtask test` (step "API contract") once per store:

    python3 contract.py --bin target/debug/pumpwatch --st target/schemathesis-venv/bin/st \
        --database sqlite:/tmp/x/pw.db --static static --out target/schemathesis/sqlite

Starts `pumpwatch serve --demo` on a free port with the given (empty) store, waits for the demo
fleet, signs in as the admin and creates an API token, and runs

    st run http://ADDR/api/openapi.json --checks all --exclude-checks ignored_auth \
        -H "Authorization: Bearer TOKEN" --seed 29 --max-time SECONDS ...

with the settings of schemathesis.toml beside this file. Exits with Schemathesis' status: any
5xx or contract violation fails. The server's log and the JUnit report go to --out.
Python's standard library only (besides Schemathesis itself).
"""

import argparse
import json
import os
import re
import subprocess
import sys
import threading
import time
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
ADMIN_PASSWORD = "contract test admin password"
SEED = "29"
# Checks that cannot apply here, by name:
# - ignored_auth: sends requests with made-up credentials and expects 401 — but every request
#   also carries the valid admin token of `-H`, which wins, so it flags the token working.
EXCLUDED_CHECKS = "ignored_auth"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bin", required=True, help="the pumpwatch binary")
    parser.add_argument("--st", required=True, help="Schemathesis' `st` command")
    parser.add_argument("--database", required=True, help="an empty store's URL")
    parser.add_argument("--static", required=True, help="the static folder to serve")
    parser.add_argument("--out", required=True, help="folder for the log and the report")
    parser.add_argument("--max-time", default="150", help="Schemathesis' time budget, s")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)

    log_path = os.path.join(args.out, "server.log")
    env = dict(os.environ, PUMPWATCH_ADMIN_PASSWORD=ADMIN_PASSWORD,
               RUST_LOG="info,sqlx=warn,diffsol=warn,tower_http=warn")
    server = subprocess.Popen(
        [args.bin, "serve", "--demo", "--addr", "127.0.0.1:0", "--database", args.database,
         "--static-dir", args.static,
         # One job worker: the jobs the run queues (training sets, training) must leave a core
         # to the requests, on a 2-core CI machine.
         "--workers", "1"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env, text=True)
    address = {}
    ready = threading.Event()

    def read_log():
        with open(log_path, "w") as log:
            for line in server.stdout:
                log.write(line)
                log.flush()
                found = re.search(r"listening on (http://\S+)$", line.strip())
                if found:
                    address["url"] = found.group(1)
                if "the demo fleet is ready" in line:
                    ready.set()

    threading.Thread(target=read_log, daemon=True).start()
    try:
        started = time.monotonic()
        if not ready.wait(timeout=300) or "url" not in address:
            sys.exit(f"contract: the demo fleet was not ready within 300 s (log: {log_path})")
        base = address["url"]
        print(f"contract: demo fleet ready at {base} in {time.monotonic() - started:.0f} s",
              flush=True)
        token = admin_token(base)
        command = [
            args.st, "--config-file", os.path.join(HERE, "schemathesis.toml"), "run",
            f"{base}/api/openapi.json", "--checks", "all", "--exclude-checks", EXCLUDED_CHECKS,
            "-H", f"Authorization: Bearer {token}", "--seed", SEED, "--max-time", args.max_time,
            "--workers", "2", "--request-timeout", "30", "--no-color",
            # No example database: each run is its seed's alone (and writes nothing beside us).
            "--generation-database", "none",
            "--report", "junit", "--report-dir", args.out,
        ]
        shown = ["Authorization: Bearer …" if c.startswith("Authorization") else c
                 for c in command]
        print("contract: $", " ".join(shown), flush=True)
        # sitecustomize.py in site/ works around a CPython 3.11 race in `ast.parse` (see there).
        st_env = dict(os.environ, PYTHONPATH=os.pathsep.join(
            p for p in (os.path.join(HERE, "site"), os.environ.get("PYTHONPATH")) if p))
        status = subprocess.call(command, env=st_env)
    finally:
        server.terminate()
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()
    sys.exit(status)


def admin_token(base):
    """Sign in as the admin, create an API token for it, and return the token."""
    def post(path, body, headers):
        request = urllib.request.Request(
            base + path, data=json.dumps(body).encode(), method="POST",
            headers={"content-type": "application/json", **headers})
        with urllib.request.urlopen(request, timeout=30) as response:
            return response, json.load(response)

    response, session = post("/api/auth/login",
                             {"username": "admin", "password": ADMIN_PASSWORD}, {})
    cookie = response.headers["set-cookie"].split(";")[0]
    _, created = post("/api/tokens", {"name": "contract test"},
                      {"cookie": cookie, "x-csrf-token": session["csrf_token"]})
    return created["token"]


if __name__ == "__main__":
    main()
