"""The Mega 2560 sketch builds with the Debian AVR toolchain and fits the chip."""
import re
import shutil
import subprocess
from pathlib import Path

import pytest

BUILD = Path(__file__).resolve().parents[1] / "firmware" / "build.sh"
CORE = Path("/usr/share/arduino/hardware/arduino/avr/cores/arduino/Arduino.h")


@pytest.mark.skipif(shutil.which("avr-gcc") is None or not CORE.exists(),
                    reason="needs gcc-avr, avr-libc and arduino-core-avr (apt)")
def test_firmware_builds_and_reports_memory(tmp_path):
    res = subprocess.run(["bash", str(BUILD), str(tmp_path)], capture_output=True, text=True,
                         timeout=300, check=False)
    assert res.returncode == 0, res.stderr
    m = re.search(r"flash (\d+) B of 253952 B .*RAM (\d+) B of 8192 B", res.stdout)
    assert m, res.stdout
    flash, ram = int(m.group(1)), int(m.group(2))
    assert 0 < flash < 253952 and 0 < ram < 8192
    hexfile = tmp_path / "ipb_daq_fw.hex"
    assert hexfile.read_text().startswith(":")
    # The one-line ISRs own the external-interrupt vectors (INT0..INT5 = __vector_1..6).
    nm = subprocess.run(["avr-nm", str(tmp_path / "ipb_daq_fw.elf")], capture_output=True,
                        text=True, check=True).stdout
    for n in range(1, 7):
        assert re.search(rf" T __vector_{n}$", nm, re.M), f"__vector_{n} not defined"
