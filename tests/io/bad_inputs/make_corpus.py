"""Write the bad-input corpus of tests/io/test_bad_inputs.py (docs/RUN_RULES.md).

Run from anywhere: ``python tests/io/bad_inputs/make_corpus.py``. It rewrites every
``NN_*`` file beside it, deterministically (fixed seed, no timestamps). Each case is a
stem with a data file and a sidecar; one of them is bad, and ``rollpipe inspect`` on the
case's data file (or the sidecar where there is no data file) must exit 2 with one line
naming the stem.
"""

from __future__ import annotations

import codecs
import gzip
import io
import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import yaml

HERE = Path(__file__).resolve().parent
RATE_HZ, N = 100.0, 150  # 1.5 s of a 2 Hz, 15 deg roll oscillation


def meta(stem: str, **over) -> dict:
    m = {
        "run_id": stem,
        "test_type": "free_to_roll",
        "model": "corpus fighter",
        "mach": 0.8,
        "qbar_pa": 30000.0,
        "velocity_mps": 265.0,
        "span_m": 0.6,
        "area_m2": 0.12,
        "ixx_kgm2": 0.05,
        "theta_deg": 8.0,
    }
    m.update(over)
    return {k: v for k, v in m.items() if v is not ...}


def columns() -> dict[str, np.ndarray]:
    t = np.arange(N) / RATE_HZ
    return {
        "time_s": t,
        "phi_deg": 15.0 * np.sin(2 * np.pi * 2.0 * t),
        "cl": -0.02 * np.sin(2 * np.pi * 2.0 * t),
    }


def csv_text(cols: dict | None = None, sep: str = ",") -> str:
    cols = columns() if cols is None else cols
    names = list(cols)
    lines = [sep.join(names)]
    for i in range(len(cols[names[0]])):
        lines.append(sep.join(format_value(cols[n][i]) for n in names))
    return "\n".join(lines) + "\n"


def format_value(v) -> str:
    return v if isinstance(v, str) else f"{float(v):.9g}"


def with_value(column: str, value, row: int = 40) -> dict:
    cols = {k: v.astype(object) for k, v in columns().items()}
    if column not in cols:
        cols[column] = np.zeros(N, dtype=object)
    cols[column][row] = value
    return cols


def scaled(column: str, factor: float) -> dict:
    cols = columns()
    cols[column] = cols[column] * factor
    return cols


def parquet_bytes(stem: str) -> bytes:
    table = pa.Table.from_pydict(columns())
    md = {b"rollpipe.run": json.dumps(meta(stem)).encode()}
    buf = io.BytesIO()
    pq.write_table(table.replace_schema_metadata(md), buf)
    return buf.getvalue()


BILLION_LAUGHS = "\n".join(
    ["a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    + [
        f"{chr(98 + i)}: &{chr(98 + i)} [" + ", ".join([f"*{chr(97 + i)}"] * 9) + "]"
        for i in range(8)
    ]
)


def cases() -> dict[str, tuple[str, bytes | None, bytes | None]]:
    """stem -> (data suffix, data bytes or None, sidecar bytes or None: the good one)."""
    good_csv = csv_text().encode()
    out: dict[str, tuple[str, bytes | None, bytes | None]] = {}

    def add(name: str, data: bytes | None, side: bytes | None = b"", suffix: str = ".csv"):
        stem = f"{len(out) + 1:02d}_{name}"
        if side == b"":
            side = yaml.safe_dump(meta(stem), sort_keys=False).encode()
        out[stem] = (suffix, data, side)

    # truncated
    add("truncated_in_header", good_csv[:9])
    add("truncated_after_header", good_csv[: good_csv.index(b"\n") + 1])
    add("truncated_after_one_row", b"\n".join(good_csv.split(b"\n")[:2]) + b"\n")
    add("empty", b"")
    add("whitespace_only", b"  \n\n \t \n")
    # binary
    rng = np.random.default_rng(16)
    add("random_bytes", rng.integers(0, 256, 3000, dtype=np.uint8).tobytes())
    add("nul_bytes", b"\x00" * 2048)
    add("png_named_csv", b"\x89PNG\r\n\x1a\n" + rng.integers(0, 256, 500, dtype=np.uint8).tobytes())
    add("gzip_named_csv", gzip.compress(good_csv, mtime=0))
    add("parquet_named_csv", parquet_bytes("x"))
    # encodings
    add("utf16", codecs.BOM_UTF16_LE + csv_text().encode("utf-16-le"))
    add("utf32", csv_text().encode("utf-32"))
    add("latin1_text", csv_text(with_value("cl", "\xe9cart")).encode("latin-1"))
    add("ebcdic", csv_text().encode("cp500"))
    # separators
    add("semicolon_separated", csv_text(sep=";").encode())
    add("tab_separated", csv_text(sep="\t").encode())
    add("space_separated", csv_text(sep=" ").encode())
    add("decimal_comma", csv_text(sep=";").replace(".", ",").encode())
    add("pipe_separated", csv_text(sep="|").encode())
    # infinities and non-numbers
    add("inf_phi", csv_text(with_value("phi_deg", "inf")).encode())
    add("minus_inf_cl", csv_text(with_value("cl", "-inf")).encode())
    add("infinity_word_time", csv_text(with_value("time_s", "Infinity", row=N - 1)).encode())
    add("overflow_1e999", csv_text(with_value("phi_deg", "1e999")).encode())
    add("text_in_cl", csv_text(with_value("cl", "n/a?")).encode())
    add(
        "all_cl_missing",
        csv_text(with_value("cl", "")).replace(",-", ",").encode()[:0]
        or (
            "time_s,phi_deg,cl\n" + "".join(f"{i / RATE_HZ:g},{i % 7},\n" for i in range(N))
        ).encode(),
    )
    # huge values
    add("huge_time", csv_text(with_value("time_s", "1e300", row=N - 1)).encode())
    add("huge_cl", csv_text(with_value("cl", "1e20")).encode())
    add("huge_extra_column", csv_text(with_value("strain_v", "3e15")).encode())
    add("huge_normal_force", csv_text(with_value("normal_force_n", "7e12")).encode())
    # wrong units
    add("cl_in_newton_metres", csv_text(scaled("cl", 18845.5)).encode())
    add("phi_in_arcminutes", csv_text(scaled("phi_deg", 60.0)).encode())
    add("theta_column_in_centidegrees", csv_text(with_value("theta_deg", "800")).encode())
    add("theta_95_deg", good_csv, None)
    add("mach_given_as_speed", good_csv, None)
    add("span_in_mm", good_csv, None)
    add("ixx_in_g_m2", good_csv, None)
    # sampling: a 2 Hz roll at 12 Hz
    t = np.arange(240) / 12.0
    add(
        "undersampled",
        csv_text(
            {"time_s": t, "phi_deg": 15 * np.sin(4 * np.pi * t), "cl": 0.01 * np.sin(4 * np.pi * t)}
        ).encode(),
    )
    # time
    add("time_decreasing", csv_text(scaled("time_s", -1.0)).encode())
    # Parquet damaged at several offsets
    pqb = parquet_bytes("p")
    for frac in (0.1, 0.5, 0.9):
        add(f"parquet_cut_{int(frac * 100)}pct", pqb[: int(len(pqb) * frac)], None, ".parquet")
    add("parquet_no_footer_magic", pqb[:-4], None, ".parquet")
    add("parquet_cut_last_byte", pqb[:-1], None, ".parquet")
    mid = len(pqb) // 2
    add("parquet_footer_zeroed", pqb[:-64] + b"\x00" * 56 + pqb[-8:], None, ".parquet")
    add(
        "parquet_footer_length_huge",
        pqb[:-8] + (2**31 - 1).to_bytes(4, "little") + b"PAR1",
        None,
        ".parquet",
    )
    add("parquet_middle_zeroed", pqb[:mid] + b"\x00" * 200 + pqb[mid + 200 :], None, ".parquet")
    # YAML sidecars
    add("yaml_billion_laughs", good_csv, (yaml.safe_dump(meta("x"))[:0] + BILLION_LAUGHS).encode())
    add("yaml_deep_nesting", good_csv, ("model: " + "[" * 5000 + "]" * 5000 + "\n").encode())
    add("yaml_python_tag", good_csv, b"run_id: !!python/object/apply:os.system ['true']\n")
    add("yaml_list", good_csv, b"- run_id\n- test_type\n")
    add("yaml_tabs", good_csv, b"run_id:\tx\n\ttest_type: free_to_roll\n")
    add("yaml_binary", good_csv, bytes(range(256)))
    return out


def fix_sidecars(all_cases: dict) -> dict:
    """Sidecars named None above are the good one with a bad value (by case name)."""
    bad_values = {
        "theta_95_deg": {"theta_deg": 95.0},
        "mach_given_as_speed": {"mach": 262.0},
        "span_in_mm": {"span_m": 600.0},
        "ixx_in_g_m2": {"ixx_kgm2": 5e5},
    }
    out = {}
    for stem, (suffix, data, side) in all_cases.items():
        name = stem[3:]
        if side is None and name in bad_values:
            side = yaml.safe_dump(meta(stem, **bad_values[name]), sort_keys=False).encode()
        elif side is None and suffix == ".parquet":
            side = yaml.safe_dump(meta(stem), sort_keys=False).encode()
        elif name == "yaml_billion_laughs":
            side = (yaml.safe_dump(meta(stem), sort_keys=False) + BILLION_LAUGHS + "\n").encode()
        out[stem] = (suffix, data, side)
    return out


def main() -> None:
    for old in HERE.glob("[0-9][0-9]_*"):
        old.unlink()
    for stem, (suffix, data, side) in fix_sidecars(cases()).items():
        if data is not None:
            (HERE / f"{stem}{suffix}").write_bytes(data)
        if side is not None:
            (HERE / f"{stem}.yaml").write_bytes(side)


if __name__ == "__main__":
    main()
