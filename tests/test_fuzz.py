"""Mutated PLY and PCD files thrown at the readers: only ScarpError may escape.

5,000 examples per format by default (10,000 in all); set
SCARP_FUZZ_EXAMPLES to run more or fewer.
"""

import io
import os
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from scarp.errors import ScarpError
from scarp.io import PointCloud, read_bytes, write_points

EXAMPLES = int(os.environ.get("SCARP_FUZZ_EXAMPLES", "5000"))


def _seeds(fmt: str, encodings: tuple[str, ...]) -> list[bytes]:
    rng = np.random.default_rng(7)
    cloud = PointCloud(rng.normal(size=(12, 3)).astype(np.float32), rng.normal(size=(12, 3)).astype(np.float32),
                       rng.integers(0, 256, size=(12, 3)).astype(np.uint8))
    seeds = []
    for encoding in encodings:
        for extras in (False, True):
            buffer = io.BytesIO()
            from scarp.io.formats import FORMATS

            FORMATS[fmt].write(buffer, cloud if extras else PointCloud(cloud.points), encoding=encoding)
            seeds.append(buffer.getvalue())
    return seeds


SEEDS = {"ply": _seeds("ply", ("ascii", "binary", "binary_big_endian")),
         "pcd": _seeds("pcd", ("ascii", "binary", "binary_compressed"))}

mutation = st.tuples(
    st.sampled_from(["flip", "delete", "insert", "truncate", "number", "duplicate_line"]),
    st.floats(0, 1),
    st.binary(min_size=1, max_size=8),
    st.sampled_from([-1, 0, 1, 2, 3, 11, 13, 255, 65536, 2 ** 31, 2 ** 40, 10 ** 15]),
)


def mutate(data: bytes, mutations) -> bytes:
    data = bytearray(data)
    for kind, where, blob, number in mutations:
        at = int(where * max(len(data) - 1, 0))
        if kind == "flip" and data:
            data[at] ^= blob[0] or 1
        elif kind == "delete":
            del data[at:at + len(blob) * 4]
        elif kind == "insert":
            data[at:at] = blob
        elif kind == "truncate":
            del data[at:]
        elif kind == "number":
            # Replace one number of the header, where counts and sizes live.
            header_end = data.find(b"end_header") if b"end_header" in data else data.find(b"DATA")
            matches = list(re.finditer(rb"-?\d+", bytes(data[:max(header_end, 0)])))
            if matches:
                m = matches[at % len(matches)]
                data[m.start():m.end()] = str(number).encode()
        elif kind == "duplicate_line":
            lines = bytes(data).split(b"\n")
            lines.insert(at % len(lines), lines[at % len(lines)])
            data = bytearray(b"\n".join(lines))
    return bytes(data)


def check_reader(fmt: str, data: bytes) -> None:
    try:
        cloud = read_bytes(data, format=fmt, name=f"fuzz.{fmt}", sample=64)
    except ScarpError as error:
        assert str(error).startswith(f"fuzz.{fmt}"), error
        return
    assert cloud.points.ndim == 2 and cloud.points.shape[1] == 3 and len(cloud.points) > 0
    assert np.isfinite(cloud.points).all()


@pytest.mark.parametrize("fmt", ["ply", "pcd"])
def test_fuzzed_files_raise_only_scarp_errors(fmt):
    @settings(max_examples=EXAMPLES, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(seed=st.sampled_from(SEEDS[fmt]), mutations=st.lists(mutation, min_size=1, max_size=4))
    def run(seed, mutations):
        check_reader(fmt, mutate(seed, mutations))

    run()


@pytest.mark.parametrize("fmt", ["ply", "pcd"])
def test_unmutated_seeds_read(fmt):
    for seed in SEEDS[fmt]:
        assert len(read_bytes(seed, format=fmt).points) == 12


def test_seeds_also_write_through_the_public_api(tmp_path):
    write_points(tmp_path / "a.pcd", np.zeros((2, 3)))
    assert (tmp_path / "a.pcd").stat().st_size > 0
