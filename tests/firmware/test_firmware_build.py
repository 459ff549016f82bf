"""The built firmware artefacts: AVR ELF target and layout, SRAM budget, generated headers,
and fault variants built into their own directories."""
from __future__ import annotations

from hil import dialect as hil_dialect
import re
import subprocess
import sys
import tomllib
import zlib

import pytest

from helpers.firmware import AVR_ELF, BUILD, DIALECT_XML, ROOT, build_firmware

EM_AVR = 83
EF_AVR_ARCH_AVR6 = 6  # atmega2560 family


@pytest.fixture(scope="module")
def built():
    build_firmware()
    return AVR_ELF


def _section_headers(elf):
    out = subprocess.run(["avr-objdump", "-h", str(elf)], check=True, capture_output=True, text=True, timeout=120).stdout
    rows = {}
    for m in re.finditer(r"^\s*\d+\s+(\.\S+)\s+([0-9a-f]+)\s+([0-9a-f]+)\s+([0-9a-f]+)", out, re.M):
        rows[m.group(1)] = dict(size=int(m.group(2), 16), vma=int(m.group(3), 16), lma=int(m.group(4), 16))
    return rows


def test_elf_is_for_the_atmega2560(built):
    data = built.read_bytes()
    assert data[:4] == b"\x7fELF"
    e_machine = int.from_bytes(data[18:20], "little")
    e_flags = int.from_bytes(data[36:40], "little")
    assert e_machine == EM_AVR
    assert e_flags & 0x7F == EF_AVR_ARCH_AVR6


def test_data_load_address_follows_text(built):
    """simavr loads .data at the end of .text: no section (e.g. .mmcu) may sit between them."""
    sec = _section_headers(built)
    assert ".mmcu" not in sec, "do not use the AVR_MCU() macro (see shared/notes/toolchain.md)"
    assert sec[".data"]["lma"] == sec[".text"]["size"]


def test_static_sram_within_budget(built):
    sec = _section_headers(built)
    static = sum(sec.get(name, {"size": 0})["size"] for name in (".data", ".bss", ".noinit"))
    print(f"static SRAM {static} B, flash {sec['.text']['size'] + sec['.data']['size']} B")
    assert static <= 4096


def test_sizes_target_passes(built):
    proc = subprocess.run(["make", "-s", "-C", str(ROOT / "firmware"), f"BUILD={BUILD}", f"PYTHON={sys.executable}", "sizes"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "static SRAM" in proc.stdout


def test_generated_param_table_matches_params_toml(built):
    header = (BUILD / "gen" / "c" / "params_gen.h").read_text()
    params = tomllib.loads((ROOT / "firmware" / "params.toml").read_text())["param"]
    assert f"#define MH_PARAM_COUNT {len(params)}" in header
    for i, p in enumerate(params):
        assert f"P_{p['name']} = {i}," in header
    want = hil_dialect.dialect_hash()
    assert f"#define MH_DIALECT_HASH 0x{want:08X}UL" in header


def test_generator_rejects_a_bad_default(tmp_path):
    bad = tmp_path / "params.toml"
    bad.write_text('[[param]]\nname = "X"\ndefault = 5.0\nmin = 0.0\nmax = 1.0\n')
    proc = subprocess.run([str(ROOT / ".venv" / "bin" / "python"), str(ROOT / "tools" / "gen_params.py"), "params",
                           "--toml", str(bad), "--dialect", str(DIALECT_XML), "--out", str(tmp_path / "h.h")],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 1
    assert "X default 5.0 outside [0.0, 1.0]" in proc.stderr


def test_fault_variant_builds_elsewhere_with_another_build_id(built, tmp_path):
    build_firmware(tmp_path, "host", extra=("VARIANT=cheap_trig",))
    normal = (BUILD / "host" / "build_id.h").read_text()
    variant = (tmp_path / "host" / "build_id.h").read_text()
    assert normal != variant
    assert (tmp_path / "host" / "mecanum_hil_host").exists()


def test_unknown_variant_is_refused(tmp_path):
    proc = subprocess.run(["make", "-s", "-C", str(ROOT / "firmware"), f"BUILD={tmp_path}", "VARIANT=bogus", "host"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode != 0
    assert "unknown VARIANT 'bogus'" in proc.stderr


def _symbols(elf):
    out = subprocess.run(["avr-nm", str(elf)], check=True, capture_output=True, text=True, timeout=120).stdout
    return {parts[2]: (int(parts[0], 16), parts[1]) for parts in (line.split() for line in out.splitlines())
            if len(parts) == 3}


def test_near_tables_below_64k_and_the_sine_table_far(built):
    """lpm reads (parameter table, fast_float's shift table) need .progmem in the first 64 KB; the 64 KB heading
    sine table is placed with the code instead (read with elpm)."""
    syms = _symbols(built)
    assert syms["__ctors_start"][0] < 0x10000, "the .progmem tables end above 64 KB"
    sine = [addr for name, (addr, _) in syms.items() if "MH_SIN_" in name]
    assert len(sine) == 4 and max(sine) + 4 * 4096 <= syms["_etext"][0]
    assert min(sine) > syms["__ctors_start"][0]


def test_the_board_links_its_own_float_add_and_mul(built):
    """__addsf3 / __mulsf3 come from boards/avr/fast_float.S, not avr-libc's wrappers (whose code would sit in
    front of __addsf3x): the fast routines are longer than avr-libc's 8-byte wrappers."""
    out = subprocess.run(["avr-nm", "-S", str(built)], check=True, capture_output=True, text=True, timeout=120).stdout
    sizes = {p[3]: int(p[1], 16) for p in (line.split() for line in out.splitlines()) if len(p) == 4}
    assert sizes.get("__addsf3", 0) > 64 and sizes.get("__mulsf3", 0) > 64, sizes


def test_sine_table_generator_rejects_an_encoding_it_cannot_tabulate(tmp_path):
    toml = tmp_path / "params.toml"
    text = (ROOT / "firmware" / "params.toml").read_text()
    assert "HEADING_LSB_PER_TURN = 65536" in text
    toml.write_text(text.replace("HEADING_LSB_PER_TURN = 65536", "HEADING_LSB_PER_TURN = 10000"))
    proc = subprocess.run([str(ROOT / ".venv" / "bin" / "python"), str(ROOT / "tools" / "gen_params.py"), "sin-table",
                           "--toml", str(toml), "--out", str(tmp_path / "s.h")], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 1
    assert "HEADING_LSB_PER_TURN = 10000" in proc.stderr and not (tmp_path / "s.h").exists()
