"""Bad-input cases: fuzzed MAVLink (hypothesis and mutated real frames), schemathesis over
every API route, malformed files on the CLI, and a flood of unsigned and forged frames."""

from __future__ import annotations

import subprocess
import tempfile
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bridges.codec import x25_crc
from bridges.emulator import EmulatorConfig, Swarm
from bridges.ingest import Ingest
from bridges.mavlink import dialect, packer
from campaign.errors import need
from campaign.harness import CLI, EMU, KEY, LINK, NS, T0_NS, feed, frames, new_session
from campaign.registry import case
from campaign.report import Row, row
from campaign.sizes import Sizes
from dcl_gcs.events import Event, RangeReport

Key = tuple[int, int, float, float]


def _ranges(events: Sequence[Event]) -> list[Key]:
    return [
        (e.source_id, e.target_id, e.range_m, e.std_m) for e in events if isinstance(e, RangeReport)
    ]


def _changed_by_telemetry(
    missing: Counter[Key], more: Counter[Key], fuzzed: Ingest, ref: Ingest
) -> bool:
    """Whether every missing range came back with another value, for robots whose altitude
    the fuzzed ingest holds differently from the reference (valid telemetry in the fuzz)."""

    def pairs(c: Counter[Key]) -> Counter[tuple[int, int]]:
        return Counter((k[0], k[1]) for k in c.elements())

    if pairs(missing) - pairs(more):  # some pair did not come back at all
        return False
    robots = {k[0] for k in missing} | {k[1] for k in missing}
    return any(fuzzed.altitude_m(r) != ref.altitude_m(r) for r in robots)


def _straddling_frame(mixed: bytes, bad: bytes, good: bytes) -> bool:
    """Whether a frame accepted from `mixed` is made of bytes from both `bad` and `good`."""
    return any(f.raw not in bad and f.raw not in good for f in frames(mixed))


def _frame(msg_id: int, payload: bytes, system_id: int, seq: int) -> bytes:
    """A CRC-valid MAVLink 2 frame around any payload (the values are whatever it holds)."""
    crc_extra = dialect().mavlink_map[msg_id].crc_extra
    head = bytes([0xFD, len(payload), 0, 0, seq & 0xFF, system_id, 1]) + msg_id.to_bytes(
        3, "little"
    )
    crc = x25_crc(head[1:] + payload + bytes([crc_extra]))
    return head + payload + crc.to_bytes(2, "little")


def _bad_values() -> list[bytes]:
    """CRC-valid frames whose values must never reach the engine."""
    d = dialect()
    mav = packer(7)
    nan, inf = float("nan"), float("inf")
    uwb = d.DCL_RANGE_SENSOR_UWB
    out = []
    for dist, std, tgt in (
        (nan, 0.01, 3), (inf, 0.01, 3), (-1.0, 0.01, 3), (1e12, 0.01, 3), (0.3, nan, 3),
        (0.3, -1.0, 3), (0.3, 0.01, 0), (0.3, 0.01, 7), (-inf, inf, 3),
    ):  # fmt: skip
        out.append(d.MAVLink_dcl_range_message(0, dist, std, tgt, uwb).pack(mav))
    out.append(d.MAVLink_dcl_ground_truth_message(0, nan, 0.0, 0.0, 3).pack(mav))
    out.append(d.MAVLink_altitude_message(0, inf, nan, inf, inf, nan, nan).pack(mav))
    return out


def _mutate(frame: bytes, rng: np.random.Generator) -> bytes:
    b = bytearray(frame)
    kind = int(rng.integers(6))
    if kind == 0:  # one bit
        i = int(rng.integers(len(b)))
        b[i] ^= 1 << int(rng.integers(8))
    elif kind == 1:  # a 16-bit burst
        i = int(rng.integers(len(b) - 1))
        b[i] ^= int(rng.integers(1, 256))
        b[i + 1] ^= int(rng.integers(256))
    elif kind == 2:  # cut short
        del b[int(rng.integers(1, len(b))) :]
    elif kind == 3:  # a byte gone
        del b[int(rng.integers(len(b)))]
    elif kind == 4:  # a byte more
        b.insert(int(rng.integers(len(b))), int(rng.integers(256)))
    else:  # the length byte lies
        b[1] = int(rng.integers(256))
    return bytes(b)


def _same_every_run(max_examples: int) -> Any:
    """hypothesis settings that draw the same examples on every run: derandomized, no
    example database, no deadline, no health check (the campaign's own sizes rule)."""
    from hypothesis import HealthCheck, settings

    return settings(
        max_examples=max_examples,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=list(HealthCheck),
    )


def _hypothesis_datagrams(n: int) -> list[bytes]:
    """n datagrams drawn by hypothesis: raw bytes, 0xFD-led bytes and CRC-valid frames with
    random payloads (any float, NaN and inf included) of the messages ingest decodes."""
    from hypothesis import given
    from hypothesis import strategies as st

    d = dialect()
    ids = [d.MAVLINK_MSG_ID_DCL_RANGE, d.MAVLINK_MSG_ID_DCL_GROUND_TRUTH, d.MAVLINK_MSG_ID_ALTITUDE,
           d.MAVLINK_MSG_ID_HEARTBEAT, d.MAVLINK_MSG_ID_GLOBAL_POSITION_INT]  # fmt: skip
    framed = st.builds(
        lambda mid, p, s, q: _frame(mid, p[: d.mavlink_map[mid].lengths and 255], s, q),
        st.sampled_from(ids),
        st.binary(min_size=0, max_size=60),
        st.integers(1, 255),
        st.integers(0, 255),
    )
    data = st.one_of(
        st.binary(max_size=400),
        st.binary(max_size=300).map(lambda b: b"\xfd" + b),
        framed,
        st.lists(framed, min_size=2, max_size=5).map(b"".join),
    )
    out: list[bytes] = []

    @given(data)
    @_same_every_run(n)
    def draw(b: bytes) -> None:
        out.append(b)

    draw()
    return out[:n]


@case("bad_input")
def fuzz(sizes: Sizes) -> Row:
    """Bad datagrams alone and mixed into valid ones, into an Ingest beside a reference
    Ingest fed only the valid parts: the same ranges must come out of both."""
    rng = np.random.default_rng(8)
    valid = [dg.data for dg in Swarm(EMU).datagrams(10.0, t0_ns=T0_NS)]
    pool = [f.raw for dg in valid[:400] for f in frames(dg)]
    bad_values = _bad_values()
    hyp = _hypothesis_datagrams(sizes.hypothesis_examples)
    fuzzed, ref = Ingest(), Ingest()
    lost = extra_bad = extra = changed = collided = 0
    kinds: Counter[str] = Counter()
    n = sizes.fuzz_datagrams
    t_ns = T0_NS
    out_events: list[Event] = []
    t_start = time.perf_counter()
    for k in range(n):
        t_ns += 1_000_000
        good = valid[k % len(valid)]
        roll = int(rng.integers(4))
        if k < len(hyp):
            bad, kind = hyp[k], "hypothesis"
        elif roll == 0:
            bad, kind = bad_values[int(rng.integers(len(bad_values)))], "bad_value"
        else:
            bad = b"".join(_mutate(pool[int(rng.integers(len(pool)))], rng) for _ in range(roll))
            kind = "mutated"
        kinds[kind] += 1
        where = int(rng.integers(3))
        mixed = (bad + good) if where == 0 else (good + bad) if where == 1 else bad
        expect = _ranges(ref.feed(good, t_ns, LINK).events) if where < 2 else []
        got_events = fuzzed.feed(mixed, t_ns, LINK).events
        out_events.extend(got_events)
        got = _ranges(got_events)
        missing = Counter(expect) - Counter(got)
        more = Counter(got) - Counter(expect)
        n_missing = sum(missing.values())
        if missing and _changed_by_telemetry(missing, more, fuzzed, ref):
            # a CRC-valid ALTITUDE / GLOBAL_POSITION_INT among the fuzz set a vehicle's
            # altitude: its later ranges come out converted to horizontal, none is lost
            changed += n_missing
            extra -= n_missing  # their converted copies are in `more`
        elif missing and _straddling_frame(mixed, bad, good):
            # a CRC-16 collision: bytes across the bad/good boundary pass as one frame and
            # eat the valid frame's start (bytes alone cannot tell which frame was real)
            collided += n_missing
        else:
            lost += n_missing
        extra += sum(more.values())
        extra_bad += sum(
            1 for s, t, r, sd in more.elements()
            if RangeReport(t_ns, s, t, r, sd).problem() is not None or t == 0
        )  # fmt: skip
    wall = time.perf_counter() - t_start
    st = fuzzed.stats(t_ns).as_dict()
    internal = st["rejected"].get("internal_error", 0)
    s = new_session(None)  # the survivors go through the engine: it must stay finite
    for ev in out_events:
        s.on_event(ev)
    est = s.tick(t_ns)
    finite = bool(np.isfinite(est.position_m).all())
    f = {
        "datagrams": n,
        "kinds": dict(kinds),
        "valid_ranges_lost": lost,
        "ranges_changed_by_fuzzed_altitude": changed,
        "ranges_lost_to_crc_collisions": collided,
        "extra_ranges": extra,
        "extra_bad_ranges": extra_bad,
        "internal_errors": internal,
        "rejected": st["rejected"],
        "engine_finite": finite,
        "wall_s": round(wall, 2),
    }
    failed = []
    if lost:
        failed.append(f"{lost} valid ranges lost beside bad frames")
    if extra_bad or internal:
        failed.append(f"{extra_bad} bad values passed, {internal} internal errors")
    if not finite:
        failed.append("the engine's estimate is not finite")
    return row(
        "fuzz",
        "bad_input",
        "datagrams from hypothesis (raw bytes, 0xFD-led, CRC-valid frames with random "
        "payloads) and mutated real frames (bit flips, bursts, cuts, inserts, lying lengths) "
        "and CRC-valid bad values, alone and beside valid frames; compared with a reference "
        "ingest fed only the valid frames; survivors fed to the engine",
        f"{n} datagrams ({kinds['hypothesis']} hypothesis, {kinds['mutated']} mutated, "
        f"{kinds['bad_value']} bad values)",
        f"{lost} valid ranges; {extra_bad} bad values let through; {internal} exceptions "
        f"({extra} random-payload ranges with valid values accepted; {changed} valid ranges "
        "converted to horizontal after a fuzzed, CRC-valid altitude report; "
        f"{collided} lost to CRC-16 collisions across the bad/good boundary)",
        failed,
        f,
        sizes.long,
    )


# -- schemathesis ----------------------------------------------------------------------------
def _fed_service(tmp: Path) -> Any:
    from dcl_gcs.app.config import ServiceConfig
    from dcl_gcs.app.service import live_service

    cfg = ServiceConfig(links=(LINK,), port=0, record=False, record_dir=str(tmp), token="tok")
    service = live_service(cfg)
    session = service.session
    t0 = time.time_ns() - 2 * NS
    swarm = Swarm(EmulatorConfig(robots=9, radius_m=0.6, noise_std_m=0.01, seed=3))
    feed(((dg.t_ns, dg.data) for dg in swarm.datagrams(1.0, t0_ns=t0)), session, t0 + NS, t0)
    return service


@case("bad_input")
def api_schema(sizes: Sizes) -> Row:
    """schemathesis over every operation, valid and invalid inputs, with and without token."""
    import itertools

    import schemathesis
    from hypothesis import given
    from hypothesis.errors import Unsatisfiable
    from schemathesis.checks import not_a_server_error
    from schemathesis.core.result import Ok
    from schemathesis.generation import GenerationMode

    from api.app import create_app
    from api.security import ApiSecurity
    from dcl_gcs.app.backend import ServiceBackend

    with tempfile.TemporaryDirectory(prefix="dcl-api-") as tmp:
        service = _fed_service(Path(tmp))
        # schemathesis calls the app as Host "testserver"
        security = ApiSecurity(token="tok", allowed_hosts=("testserver",))
        app = create_app(ServiceBackend(service), service.hub, security)
        schema = schemathesis.openapi.from_asgi("/openapi.json", app)
        calls = 0
        problems: Counter[str] = Counter()
        ops = []
        for result in schema.get_all_operations():
            if isinstance(result, Ok):
                ops.append(result.ok())
            else:  # an operation schemathesis cannot even read is a finding too
                problems[f"schema: {type(result.err()).__name__}: {result.err()}"] += 1
        for op, mode in itertools.product(ops, (GenerationMode.POSITIVE, GenerationMode.NEGATIVE)):
            if mode is GenerationMode.NEGATIVE and not (
                "{" in op.path or op.method.upper() in ("PUT", "PATCH")
            ):
                continue

            @given(case=op.as_strategy(mode))
            @_same_every_run(sizes.api_examples)
            def check(case: Any) -> None:
                nonlocal calls
                skip = [not_a_server_error] if case.path == "/api/v1/ready" else []
                for headers in ({"Authorization": "Bearer tok"}, {}):
                    calls += 1
                    try:
                        case.call_and_validate(headers=headers, excluded_checks=skip)
                    except Exception as exc:
                        problems[f"{case.method.upper()} {case.path}: {type(exc).__name__}"] += 1

            try:
                check()
            except Unsatisfiable:
                problems[f"{op.method.upper()} {op.path}: no {mode.name.lower()} case"] += 0
        service.recording.stop()
    f = {"operations": len(ops), "calls": calls, "problems": dict(problems)}
    failed = [f"{k} x{v}" for k, v in problems.items()]
    return row(
        "api_schema",
        "bad_input",
        "schemathesis over every OpenAPI operation (valid and invalid inputs, with and "
        "without the token) on a service holding emulator data: no 5xx, no undocumented "
        "status, responses match their schema",
        f"{len(ops)} operations, {calls} calls",
        f"{sum(problems.values())} failing calls",
        failed,
        f,
        sizes.long,
    )


# -- malformed files on the CLI --------------------------------------------------------------
def _bad_files(tmp: Path) -> list[tuple[str, list[str]]]:
    """(label, argv) of every malformed-file case; files written under tmp."""

    def put(name: str, data: bytes | str) -> str:
        p = tmp / name
        p.write_bytes(data.encode() if isinstance(data, str) else data)
        return str(p)

    cases: list[tuple[str, list[str]]] = []
    tomls: dict[str, bytes | str] = {
        "syntax": "[service\nport = ",
        "type": '[service]\nport = "eighty"\n',
        "range": "[service]\nport = 99999\n",
        "unknown": "[service]\ncolour = 1\n",
        "not_table": "service = 3\n",
        "nan": "[service]\ntick_hz = nan\n",
        "binary": b"\xff\xfe\x00\x01[service]",
    }
    for name, text in tomls.items():
        cases.append((f"toml {name}", ["serve", "--config", put(f"{name}.toml", text)]))
    cases.append(("toml missing", ["serve", "--config", str(tmp / "none.toml")]))
    csvs: dict[str, bytes | str] = {
        "words": "x,y\nleft,right\n",
        "one_column": "0.1\n0.2\n0.3\n",
        "ragged": "0,0\n1\n1,1\n0.5,0.5\n",
        "nan": "0,0\n1,nan\n1,1\n",
        "two_rows": "0,0\n1,1\n",
        "empty": "",
        "binary": b"\x00\xff\xfe\x80,\x81\n" * 5,
    }
    for name, text in csvs.items():
        f = put(f"{name}.csv", text)
        cases.append((f"csv {name}", ["simulate", "--formation", f, "--seeds", "0"]))
    mcaps = {
        "junk": b"not an mcap file at all",
        "empty": b"",
        "magic_only": b"\x89MCAP0\r\n",
        "magic_then_junk": b"\x89MCAP0\r\n" + bytes(range(256)) * 4,
    }
    for name, data in mcaps.items():
        f = put(f"{name}.mcap", data)
        cases.append((f"mcap {name} info", ["logs", "info", f]))
        cases.append((f"mcap {name} recover", ["logs", "recover", f, "-o", str(tmp / "o.mcap")]))
        cases.append((f"mcap {name} replay", ["replay", f, "--verify", "--no-progress"]))
    return cases


@case("bad_input")
def bad_files(sizes: Sizes) -> Row:
    """Each malformed TOML config, CSV formation and MCAP file: one error line, exit 2."""
    bad: list[str] = []
    n = 0
    with tempfile.TemporaryDirectory(prefix="dcl-bad-") as tmp:
        for label, argv in _bad_files(Path(tmp)):
            n += 1
            try:
                r = subprocess.run([*CLI, *argv], capture_output=True, text=True, timeout=20)
            except subprocess.TimeoutExpired:
                bad.append(f"{label}: still running after 20 s")
                continue
            lines = r.stderr.strip().splitlines()
            if r.returncode != 2 or len(lines) != 1 or not lines[0].startswith("dcl-gcs "):
                bad.append(
                    f"{label}: exit {r.returncode}, {len(lines)} stderr lines ({lines[-1:]})"
                )
    return row(
        "bad_files",
        "bad_input",
        "malformed TOML configs (`serve --config`), CSV formations (`simulate --formation`) "
        "and MCAP files (`logs info`, `logs recover`, `replay --verify`): each must give one "
        "`dcl-gcs CMD: error: ...` line and exit 2",
        f"{n} files/commands",
        f"{len(bad)} without one clear error line",
        bad,
        {"cases": n, "bad": bad},
        sizes.long,
    )


# -- signing flood ---------------------------------------------------------------------------
@case("bad_input")
def signing_flood(sizes: Sizes) -> Row:
    """Signed traffic plus a flood of unsigned, wrongly signed and replayed frames: the flood
    is rejected and counted, and the engine's estimates equal those of the signed traffic alone."""
    d = 10.0
    signed_cfg = EmulatorConfig(**{**EMU.__dict__, "signing_key": KEY})
    signed = [(dg.t_ns, dg.data) for dg in Swarm(signed_cfg, T0_NS).datagrams(d, t0_ns=T0_NS)]
    unsigned = [dg.data for dg in Swarm(EMU, T0_NS).datagrams(d, t0_ns=T0_NS)]
    wrong_cfg = EmulatorConfig(**{**EMU.__dict__, "signing_key": bytes(32)})
    wrong = [dg.data for dg in Swarm(wrong_cfg, T0_NS + NS).datagrams(d, t0_ns=T0_NS)]
    rng = np.random.default_rng(5)
    sent: Counter[str] = Counter()
    mixed: list[tuple[int, bytes]] = []
    per_dg = max(1, sizes.flood_frames // len(signed))
    for k, (t, data) in enumerate(signed):
        mixed.append((t, data))
        for _ in range(per_dg):
            which = int(rng.integers(3))
            if which == 0:
                dg, kind = unsigned[int(rng.integers(len(unsigned)))], "unsigned"
            elif which == 1:
                dg, kind = wrong[int(rng.integers(len(wrong)))], "bad_signature"
            else:
                dg, kind = signed[int(rng.integers(max(1, k)))][1], "replayed"
            sent[kind] += len(frames(dg))
            mixed.append((t, dg))
    end = T0_NS + int(d * NS) + NS
    clean, flooded = new_session(KEY), new_session(KEY)
    t_start = time.perf_counter()
    feed(signed, clean, end)
    feed(mixed, flooded, end)
    wall = time.perf_counter() - t_start
    rej = dict(need(flooded.report(end), "the session has no MAVLink ingest").rejected)
    clean_est = need(clean.latest, "the signed traffic alone gave no estimate")
    flooded_est = need(flooded.latest, "the flooded session gave no estimate")
    same = bool(np.array_equal(clean_est.position_m, flooded_est.position_m))
    f: dict[str, Any] = {
        "sent": dict(sent),
        "rejected": rej,
        "signed_ranges_clean": clean.counters.ranges,
        "signed_ranges_flooded": flooded.counters.ranges,
        "estimates_identical": same,
        "wall_s": round(wall, 2),
    }
    failed = [
        f"{k}: sent {n}, rejected {rej.get(k, 0)}" for k, n in sent.items() if rej.get(k) != n
    ]
    if f["signed_ranges_clean"] != f["signed_ranges_flooded"] or not same:
        failed.append("signed traffic did not flow unchanged")
    return row(
        "signing_flood",
        "bad_input",
        "signing on; signed emulator traffic (25 robots, 10 s) with unsigned, wrongly signed "
        "and replayed frames mixed in; rejections counted by kind; final estimate compared "
        "with the signed traffic alone",
        f"{sum(sent.values())} forged frames beside {f['signed_ranges_clean']} signed ranges",
        f"{f['signed_ranges_clean'] - f['signed_ranges_flooded']} signed ranges; estimate "
        f"{'bit-identical' if same else 'DIFFERENT'}",
        failed,
        f,
        sizes.long,
    )
