"""Hardware in the loop over UDP on the loopback: lockstep equals `uavrig sim`, the C client works,
and the plant side survives loss, a stall, a client that dies and a client that speaks garbage."""

from __future__ import annotations

import shutil
import socket
import subprocess
import threading
import time

import numpy as np
import pytest

from uavrig import sim
from uavrig.hil import protocol as wire
from uavrig.hil.client import handshake, run_client
from uavrig.hil.server import ServeOptions, serve
from uavrig.scenario.schema import Scenario, load_scenario


class Server:
    """serve() in a thread on a free port."""

    def __init__(self, scenario, **options) -> None:
        self.port = None
        self.ready = threading.Event()
        self.result = self.stats = self.error = None
        self.lines: list[str] = []

        def listening(port):
            self.port = port
            self.ready.set()

        def target():
            try:
                self.result, self.stats = serve(scenario, ServeOptions(port=0, **options), on_listening=listening,
                                                log=self.lines.append)
            except BaseException as exc:  # noqa: BLE001 - reported by join()
                self.error = exc
                self.ready.set()

        self.thread = threading.Thread(target=target, daemon=True)
        self.thread.start()
        assert self.ready.wait(10)

    def join(self, timeout: float = 60.0):
        self.thread.join(timeout)
        assert not self.thread.is_alive(), "server did not finish"
        if self.error is not None:
            raise self.error
        return self.result


def test_lockstep_python_client_equals_sim(short_scenario):
    sc = short_scenario("scenario3", 6.0)  # the move and the first swings; all of scenario 3: the C client's test
    srv = Server(sc)
    report = run_client("lqr", port=srv.port, scenario=sc)
    res = srv.join()
    ref = sim.run(sc, "lqr")
    assert res.meta["end_reason"] == "completed" and report.answered == len(ref.t)
    m = res.metrics
    assert m["packets_lost"] == 0 and m["packets_late"] == 0 and m["watchdog_trips"] == 0
    # the commands cross the wire as propeller thrusts and are mixed back ([T, M] -> [T_l, T_r] ->
    # [T, M]): round-off of ~1e-15 N, which the stable closed loop does not amplify: 1e-9 as the
    # issue asks, with six orders of margin
    np.testing.assert_allclose(res.x, ref.x, rtol=0, atol=1e-9)
    for key in ("settling_time", "final_error", "max_abs_phi", "iae"):
        if key in ref.metrics and isinstance(ref.metrics[key], dict):
            for sub, v in ref.metrics[key].items():
                assert m[key][sub] == pytest.approx(v, abs=1e-9), (key, sub)
        elif key in ref.metrics:
            assert m[key] == pytest.approx(ref.metrics[key], abs=1e-9), key
    assert m["latency_ms"]["median"] > 0


CC = shutil.which("cc") or shutil.which("gcc")


@pytest.mark.slow
@pytest.mark.skipif(CC is None, reason="no C compiler")
def test_c_hil_client_completes_scenario3(tmp_path):
    from uavrig.cli import main

    lib = tmp_path / "c"
    assert main(["export-c", "--ctrl", "lqr", "--out", str(lib)]) == 0
    subprocess.run(["make", "-s", "-C", str(lib), f"CC={CC}", "hil_client"], check=True, capture_output=True)
    srv = Server("scenario3")
    client = subprocess.run([str(lib / "hil_client"), "127.0.0.1", str(srv.port)], capture_output=True, text=True,
                            timeout=60, check=False)
    res = srv.join()
    assert client.returncode == 0, client.stderr
    ref = sim.run("scenario3", "lqr")
    assert res.meta["end_reason"] == "completed" and res.metrics["packets_lost"] == 0
    # the C library gives the Python commands to ~1e-13 N (test_export_c) and clips the motors itself
    np.testing.assert_allclose(res.x, ref.x, rtol=0, atol=1e-9)


def test_ten_percent_loss_is_counted_and_survived(short_scenario):
    sc = short_scenario("scenario3", 2.0)
    srv = Server(sc, drop=0.1, drop_seed=3, command_timeout=0.05, resends=0)
    run_client("lqr", port=srv.port, scenario=sc)
    res = srv.join()
    m = res.metrics
    assert res.meta["end_reason"] == "completed"
    n = len(res.t)
    # 40 samples, 10 % of the commands thrown away (seeded), no re-sends: each is a lost command; on a
    # loaded machine a command can also miss its 50 ms and arrive late (counted late, not lost), and
    # the last sample's late command may come after the run (then lost)
    dropped = srv.stats.dropped
    # (the hook also throws away answers to the first MEASUREMENT's re-sends, sent while the client
    # was still designing: `dropped` can exceed the lost commands)
    assert n == 40 and 1 <= dropped <= 12
    assert 1 <= m["packets_lost"] <= dropped + 1
    assert m["samples_without_command"] == m["packets_lost"] + m["packets_late"]
    assert m["measurements_resent"] == 0


def test_lockstep_resends_recover_ten_percent_loss(short_scenario):
    sc = short_scenario("scenario3", 2.0)
    srv = Server(sc, drop=0.1, drop_seed=3, command_timeout=0.3)  # two re-sends, 0.1 s apart

    def answer(k, msg, sock, hover):
        sock.send(wire.command(k, (hover, hover)))  # every copy answered at once, as a client must

    _raw_client(srv.port, answer)
    res = srv.join()
    m = res.metrics
    dropped = srv.stats.dropped
    # 10 % of the answers thrown away (seeded; this client answers at once, so the draws are the same
    # each run): each lost command is asked for again by a re-sent MEASUREMENT and its second answer
    # applied; a sample goes without only when all three answers are thrown away, which this seed
    # never does
    assert res.meta["end_reason"] == "completed" and dropped >= 2
    assert m["packets_lost"] == 0 and m["samples_without_command"] == 0 and m["watchdog_trips"] == 0
    assert m["measurements_resent"] >= dropped


def test_lockstep_resends_the_measurement_of_a_lost_command_a_bounded_number_of_times(short_scenario):
    sc = short_scenario("scenario3", 1.0)
    srv = Server(sc, command_timeout=0.6, resends=2)  # 0.2 s apart: a loaded machine answers well within
    copies: dict[int, int] = {}

    def answer(k, msg, sock, hover):
        copies[k] = copies.get(k, 0) + 1
        if (k == 5 and copies[k] == 1) or k == 9:  # the first answer to 5 is lost; 9 is never answered
            return True
        sock.send(wire.command(k, (hover, hover)))
        return True

    _raw_client(srv.port, answer)
    res = srv.join()
    m = res.metrics
    assert copies[5] == 2 and copies[9] == 3  # 9: sent, then re-sent twice, then given up
    assert m["measurements_resent"] == 3 and m["packets_lost"] == 1 and m["samples_without_command"] == 1
    assert m["packets_duplicate"] == 0 and res.meta["end_reason"] == "completed"


def test_every_duplicate_is_counted_the_first_samples_too(short_scenario):
    sc = short_scenario("scenario3", 1.0)
    srv = Server(sc, command_timeout=1.0)

    def answer(k, msg, sock, hover):
        for _ in range(2):  # every command sent twice
            sock.send(wire.command(k, (hover, hover)))

    _raw_client(srv.port, answer)
    res = srv.join()
    m, n = res.metrics, len(res.t)
    # one duplicate per sample but the last (the run ends before the server reads it); a re-sent
    # MEASUREMENT (only on a very slow machine: after 0.33 s) is answered twice again, one expected
    assert n == 20 and n - 1 <= m["packets_duplicate"] <= n - 1 + m["measurements_resent"]


def _raw_client(port: int, answer, *, timeout: float = 5.0) -> list[int]:
    """A protocol-level client: answer(k, msg, sock, hover) decides what to send for each measurement
    (False: stop listening, as a client that dies). Returns the BYE reasons received."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.connect(("127.0.0.1", port))
    handshake(sock, "test client", 10.0)  # HELLO until SETUP (the server may not listen yet)
    sock.settimeout(timeout)
    hover = 0.5 * 9.81 * 1.0
    byes: list[int] = []
    while True:
        try:
            msg = wire.decode(sock.recv(512))
        except TimeoutError:
            break
        if msg.type == wire.BYE:
            byes.append(msg.fields[0])
            break
        if answer(msg.seq, msg, sock, hover) is False:
            break
    sock.close()
    return byes


def test_stall_of_three_samples_trips_the_watchdog_once_in_realtime(short_scenario):
    sc = short_scenario("scenario3", 1.5)
    srv = Server(sc, realtime=True, watchdog=0.1)
    u_hover = sc.params.u_hover

    def answer(k, msg, sock, _):
        if k == 10:
            time.sleep(3 * sc.Ts)  # the controller stalls for three sample periods
        sock.send(wire.command(k, (u_hover[0] / 2, u_hover[0] / 2)))

    _raw_client(srv.port, answer)
    res = srv.join()
    m = res.metrics
    assert res.meta["end_reason"] == "completed"
    assert m["watchdog_trips"] == 1 and m["packets_late"] >= 2
    kinds = [e["kind"] for e in res.meta["link"]["events"]]
    assert "watchdog" in kinds and "recovered" in kinds
    # during the failsafe ('cut') both propellers were at 0 N
    assert np.any(np.all(res.motors == 0.0, axis=1))


def test_client_that_dies_mid_run_ends_the_run_as_link_lost(tmp_path, short_scenario):
    srv = Server(short_scenario("scenario3", 2.0), command_timeout=0.05, give_up=0.3)

    def answer(k, msg, sock, hover):
        if k == 8:
            return False  # the client process dies here
        sock.send(wire.command(k, (hover, hover)))
        return True

    _raw_client(srv.port, answer)
    res = srv.join()
    assert res.meta["end_reason"] == "link_lost" and not res.complete
    assert 8 <= len(res.t) <= 20 and res.metrics["watchdog_trips"] == 1
    saved = res.save(tmp_path / "run")  # saved like any run
    assert (saved / "meta.json").exists()


def test_garbage_is_refused_and_logged_never_crashes_the_server(short_scenario):
    sc = short_scenario("scenario3", 1.0)
    srv = Server(sc)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.connect(("127.0.0.1", srv.port))
        for junk in (b"", b"hello", b"UVRG\x09\x01" + bytes(40), bytes(range(256)), b"UVRG\x01\x63" + bytes(10)):
            sock.send(junk)
        time.sleep(0.05)
        report_holder = {}
        t = threading.Thread(target=lambda: report_holder.update(r=run_client("lqr", port=srv.port, scenario=sc)))
        t.start()
        time.sleep(0.3)
        sock.send(b"\xff" * 30)  # from another address during the run: refused, counted
        t.join(30)
        res = srv.join()
    assert res.meta["end_reason"] == "completed"
    assert res.metrics["packets_bad"] >= 5
    assert any("version" in line or "magic" in line for line in srv.lines)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow  # two interpreters importing MuJoCo and python-control: 5-20 s on a shared machine
def test_cli_serve_and_client_in_two_processes(tmp_path):
    import json
    import sys

    scen = tmp_path / "short.yaml"
    scen.write_text("name: short\nduration: 1.0\nreference:\n  steps:\n    - {t: 0.0, x: 0.2, y: 0.1}\n")
    port = str(_free_port())
    out = tmp_path / "run"
    server = subprocess.Popen([sys.executable, "-m", "uavrig.cli", "hil", "serve", str(scen), "--port", port,
                               "--out", str(out), "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True)
    client = subprocess.run([sys.executable, "-m", "uavrig.cli", "hil", "client", "--ctrl", "lqr", "--port", port,
                             "--scenario", str(scen)], capture_output=True, text=True, timeout=60, check=False)
    stdout, stderr = server.communicate(timeout=60)
    assert client.returncode == 0, client.stderr
    assert server.returncode == 0, stderr
    m = json.loads(stdout)
    assert m["packets_lost"] == 0 and m["watchdog_trips"] == 0 and m["out"] == str(out)
    assert (out / "meta.json").exists() and "answered 20 measurements" in client.stderr


@pytest.mark.parametrize(("argv", "words"), [
    (["hil", "serve", "scenario3", "--port", "70000"], "--port"),
    (["hil", "serve", "no-such-scenario"], "unknown scenario"),
    (["hil", "serve", "scenario3", "--drop", "1.5"], "--drop"),
    (["hil", "serve", "scenario3", "--watchdog", "0"], "--watchdog"),
    (["hil", "serve", "scenario3", "--resends", "-1"], "--resends"),
    (["hil", "client", "--ctrl", "lqr", "--port", "0"], "--port"),
    (["hil", "client", "--ctrl", "no-such-controller", "--port", "9", "--timeout", "0.3"], ""),
])
def test_cli_bad_input_is_one_line_and_exit_2(argv, words, capsys):
    from uavrig.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("uavrig: error:") and words in err[0]


def test_lockstep_with_the_realism_models_equals_sim(short_scenario):
    sc = short_scenario("lab", 3.0)  # motor lag, thrust map, delays, sensor faults, the supervisor
    srv = Server(sc)
    run_client("lqr", port=srv.port, scenario=sc, preset="design1")
    res = srv.join()
    ref = sim.run(sc, "lqr", preset="design1")
    assert type(srv.result).__name__ == "RunResult" and res.meta["end_reason"] == ref.meta["end_reason"]
    # the same rig models on both paths; only the thrusts' mixing round trip differs (~1e-15 N)
    np.testing.assert_allclose(res.x, ref.x, rtol=0, atol=1e-9)
    assert res.metrics["command_delay_s"] == ref.metrics["command_delay_s"] > 0


def test_bye_reasons_tell_completed_diverged_and_link_lost_apart(short_scenario):
    sc = short_scenario("scenario3", 0.5)
    srv = Server(sc)
    assert _raw_client(srv.port, lambda k, msg, sock, hover: sock.send(wire.command(k, (hover, hover)))) == [
        wire.BYE_DONE]
    assert srv.join().meta["end_reason"] == "completed"

    srv = Server(short_scenario("scenario3", 3.0))  # one propeller at full thrust, the other off: the rig flips over
    tmax = load_scenario("scenario3").params.thrust_max
    assert _raw_client(srv.port, lambda k, msg, sock, hover: sock.send(wire.command(k, (0.0, tmax)))) == [
        wire.BYE_DIVERGED]
    assert srv.join().meta["end_reason"] == "diverged"

    srv = Server(short_scenario("scenario3", 2.0), command_timeout=0.02, give_up=0.2)  # answers sample 0, then listens

    def silent(k, msg, sock, hover):
        if k == 0:
            sock.send(wire.command(k, (hover, hover)))

    assert _raw_client(srv.port, silent) == [wire.BYE_LINK_LOST]
    assert srv.join().meta["end_reason"] == "link_lost"


def test_bad_datagrams_from_the_client_are_counted_and_said_alike(short_scenario):
    srv = Server(short_scenario("scenario3", 0.5), resends=0)  # no re-sent measurement answered twice when slow

    def answer(k, msg, sock, hover):
        if k == 3:
            sock.send(wire.command(k, (float("nan"), hover)))  # non-finite thrust
            sock.send(wire.measurement(k, *msg.fields))  # the measurement echoed back
            flagged = bytearray(wire.command(k, (hover, hover)))
            flagged[6] = 1  # reserved flags not 0
            sock.send(bytes(flagged))
        sock.send(wire.command(k, (hover, hover)))

    _raw_client(srv.port, answer)
    res = srv.join()
    assert res.meta["end_reason"] == "completed" and res.metrics["packets_bad"] == 3
    said = [line for line in srv.lines if line.startswith("bad datagram")]
    assert len(said) == 3
    assert "non-finite" in said[0] and "MEASUREMENT from the client" in said[1] and "flags 0x0001" in said[2]
    assert [e["kind"] for e in res.meta["link"]["events"]].count("bad") == 3


def test_flags_other_than_zero_are_refused_by_decode():
    data = bytearray(wire.bye(wire.BYE_CLIENT_QUIT))
    assert wire.decode(bytes(data)).fields == (wire.BYE_CLIENT_QUIT,)
    data[7] = 0x80
    with pytest.raises(wire.ProtocolError, match="flags 0x8000"):
        wire.decode(bytes(data))


def test_a_client_that_never_answers_the_first_measurement_is_no_run(short_scenario):
    srv = Server(short_scenario("scenario3", 1.0), wait=0.4, give_up=0.1)
    byes = _raw_client(srv.port, lambda k, msg, sock, hover: None, timeout=3.0)  # HELLO, then silence
    with pytest.raises(TimeoutError, match="answered no MEASUREMENT within 0.4 s"):
        srv.join()
    assert byes == [wire.BYE_LINK_LOST]  # told, not left waiting


def _serve_cli(tmp_path, answer, *extra: str) -> tuple[int, list[int]]:
    """`uavrig hil serve` in this process on a 1 s scenario, a raw client in a thread."""
    from uavrig.cli import main

    scen = tmp_path / "short.yaml"
    scen.write_text("name: short\nduration: 1.0\nreference:\n  steps:\n    - {t: 0.0, x: 0.2, y: 0.1}\n")
    port = _free_port()
    byes: list[int] = []
    client = threading.Thread(target=lambda: byes.extend(_raw_client(port, answer)))
    client.start()
    code = main(["hil", "serve", str(scen), "--port", str(port), "--out", str(tmp_path / "run"), *extra])
    client.join(10)
    return code, byes


def test_cli_link_lost_says_so_once_and_prints_no_nan(tmp_path, capsys):
    def first_only(k, msg, sock, hover):
        if k == 0:
            sock.send(wire.command(k, (hover, hover)))

    code, byes = _serve_cli(tmp_path, first_only, "--command-timeout", "0.02", "--give-up", "0.2")
    out, err = capsys.readouterr()
    assert code == 4 and byes == [wire.BYE_LINK_LOST]
    assert (out + err).count("saved the") == 1 and "saved the partial run in" in err and "link lost" not in out
    link = next(line for line in out.splitlines() if line.startswith("link:"))
    assert "round trip median n/a, p99 n/a, max n/a" in link and "nan" not in out
    assert "0 out of order" in link and "samples without command" in link


def test_cli_ctrl_c_saves_the_partial_run_over_an_older_one(tmp_path, monkeypatch, capsys, short_scenario):
    from uavrig.hil import server as hil_server
    from uavrig.results.run import RunResult

    sim.run(short_scenario("scenario3", 0.5), "lqr").save(tmp_path / "run")  # an older, completed run there
    real = hil_server._link_rig

    def link_rig(sc):
        rig = real(sc)
        advance = rig.advance

        def advance_until_ctrl_c(*args, **kwargs):
            if rig.k == 6:
                raise KeyboardInterrupt  # Ctrl-C while the plant steps sample 6
            return advance(*args, **kwargs)

        rig.advance = advance_until_ctrl_c
        return rig

    monkeypatch.setattr(hil_server, "_link_rig", link_rig)
    code, byes = _serve_cli(tmp_path, lambda k, msg, sock, hover: sock.send(wire.command(k, (hover, hover))))
    err = capsys.readouterr().err
    assert code == 130 and byes == [wire.BYE_SERVER_ERROR]
    saved = RunResult.load(tmp_path / "run")
    assert saved.meta["end_reason"] == "interrupted" and not saved.complete and len(saved.t) == 6
    assert saved.meta["scenario"] == "short" and "saved the partial run in" in err


def test_client_help_names_no_option_it_lacks(capsys):
    from uavrig.cli import main

    with pytest.raises(SystemExit):
        main(["hil", "client", "--help"])
    text = capsys.readouterr().out
    assert "--set" in text and "--param" not in text and "rig parameters" in text.lower()


def test_client_warns_when_it_designs_for_another_rig_than_the_served_one(short_scenario):
    sc = short_scenario("scenario3", 0.5)
    other = Scenario.from_dict({**sc.raw, "params": {"a1": 0.25}}, source="scenario3, other arm")
    srv = Server(sc)
    report = run_client("lqr", port=srv.port, scenario=other)
    srv.join()
    assert len(report.warnings) == 1 and "a1 = 0.225" in report.warnings[0] and "0.25" in report.warnings[0]
    srv = Server(sc)
    assert run_client("lqr", port=srv.port, scenario=sc).warnings == []
    srv.join()


def test_a_client_that_says_bye_before_its_first_command_leaves_no_run(tmp_path, capsys):
    # docs/hil.md: no run is saved when the run never started; the client quit: exit 4
    def quit_at_once(k, msg, sock, hover):
        sock.send(wire.bye(wire.BYE_CLIENT_QUIT))

    code, byes = _serve_cli(tmp_path, quit_at_once)
    err = capsys.readouterr().err
    assert code == 4 and byes == [wire.BYE_CLIENT_QUIT]
    assert not (tmp_path / "run" / "meta.json").exists(), "a 0-sample run was saved"
    assert "said BYE before its first COMMAND" in err and "no run" in err


def test_the_ready_line_names_the_bound_port_of_port_0(tmp_path):
    # docs/hil.md: with --port 0 a client reads the port from the one line the server prints when it listens
    import re
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "uavrig.cli", "hil", "serve", "scenario1", "--port", "0",
                             "--wait", "0.5", "--out", str(tmp_path / "run")], stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stderr.readline()
    finally:
        proc.communicate(timeout=60)  # waits, reads the rest and closes the pipe
    m = re.fullmatch(r"uavrig hil: serving (\S+) \((lockstep|realtime), Ts = (\S+) s\) on udp://([\d.]+):(\d+); "
                     r"waiting for a client\n", line)
    assert m is not None, line
    assert m.group(1) == "scenario1" and int(m.group(5)) > 0


def test_c_hil_client_refuses_a_bad_port_and_says_at_once_that_it_waits(tmp_path):
    from uavrig.cli import main

    lib = tmp_path / "c"
    assert main(["export-c", "--ctrl", "lqr", "--out", str(lib)]) == 0
    subprocess.run(["make", "-s", "-C", str(lib), f"CC={CC}", "hil_client"], check=True, capture_output=True)
    for port in ("99999", "0", "90x"):
        bad = subprocess.run([str(lib / "hil_client"), "127.0.0.1", port], capture_output=True, text=True, timeout=10,
                             check=False)
        assert bad.returncode == 2 and "port" in bad.stderr and bad.stderr.count("\n") == 1, (port, bad.stderr)
    # nobody listens: the first line says what it does, before any wait (not 30 s of silence)
    proc = subprocess.Popen([str(lib / "hil_client"), "127.0.0.1", str(_free_port())], stderr=subprocess.PIPE,
                            text=True)
    try:
        line = proc.stderr.readline()
    finally:
        proc.kill()
        proc.communicate(timeout=10)
    assert line.startswith("hil_client: waiting for SETUP from 127.0.0.1:") and "30 s" in line, line
