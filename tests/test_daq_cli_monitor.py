"""``ipb daq-monitor`` against the emulator on a pty."""
import argparse
import threading

from ipb_bringup.cli import main as ipb_main
from ipb_daq import cli_daq_monitor
from ipb_daq.emulator import FirmwareEmulator
from ipb_daq.emulator_main import PtyEndpoint, run


def parse(argv):
    ap = argparse.ArgumentParser()
    cli_daq_monitor.add_arguments(ap)
    return ap.parse_args(argv)


def test_monitor_prints_units_and_flags(tmp_path, capsys):
    link = str(tmp_path / "daq")
    ep = PtyEndpoint(link)
    emu = FirmwareEmulator("thesis", [0.0, 0.5, 0.0, 0.0])
    stop = threading.Event()
    feeder = threading.Thread(target=run, args=(emu, ep), kwargs=dict(duration=5.0, stop=stop.is_set))
    feeder.start()
    try:
        code = cli_daq_monitor.main(parse(["--port", link, "--duration", "0.8", "--print-rate", "10",
                                           "--clear-latch"]))
    finally:
        stop.set()
        feeder.join(10)
        ep.close()
    out = capsys.readouterr().out.splitlines()
    assert code == 0
    lines = [l for l in out if l.startswith("seq")]
    assert len(lines) >= 3 and "watchdog" in lines[-1] and "deg" in lines[-1]
    assert out[-1].startswith("frames ") and "rejected 0" in out[-1]
    assert emu.rx.stats.frames_ok == 1                # the CLEAR_LATCH arrived


def test_bad_input_exit_2(tmp_path, capsys):
    assert ipb_main(["daq-monitor", "--port", str(tmp_path / "none")]) == 2
    assert ipb_main(["daq-monitor", "--rig", "nope", "--port", "x"]) == 2
    assert ipb_main(["daq-monitor", "--port", "x", "--print-rate", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(e.startswith("ipb daq-monitor: error:") for e in err)
