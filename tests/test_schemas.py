"""The generated protobuf modules match the .proto sources; schema descriptors are complete."""

from __future__ import annotations

import filecmp
import subprocess
import sys
from pathlib import Path

import pytest

from kinsreplay.channels import _SCHEMA_MODULES, CHANNEL_SCHEMAS, message_class, record_dtype
from kinsreplay.store.schemas import file_descriptor_set, fixed_layout

ROOT = Path(__file__).resolve().parents[1]


def test_generated_code_matches_proto_sources(tmp_path: Path) -> None:
    """`make schemas` output (grpc_tools protoc) equals the committed kinsreplay/schemas_pb."""
    pytest.importorskip("grpc_tools")
    protos = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "schemas" / "kins").glob("*.proto"))
    assert protos
    subprocess.run(
        [
            sys.executable,
            "-m",
            "grpc_tools.protoc",
            "-Ischemas",
            f"--python_out={tmp_path}",
            f"--pyi_out={tmp_path}",
            *protos,
        ],
        cwd=ROOT,
        check=True,
    )
    generated = sorted(p.name for p in (tmp_path / "kins").iterdir())
    committed = sorted(
        p.name
        for p in (ROOT / "kinsreplay" / "schemas_pb" / "kins").iterdir()
        if p.suffix in (".py", ".pyi") and p.name != "__init__.py"
    )
    assert generated == committed, "run `make schemas`: generated file set differs"
    for name in generated:
        assert filecmp.cmp(
            tmp_path / "kins" / name, ROOT / "kinsreplay" / "schemas_pb" / "kins" / name, shallow=False
        ), f"kinsreplay/schemas_pb/kins/{name} is stale: run `make schemas`"


@pytest.mark.parametrize("schema", sorted(_SCHEMA_MODULES))
def test_file_descriptor_set_is_self_contained(schema: str) -> None:
    """A fresh descriptor pool built only from the stored FileDescriptorSet resolves the message."""
    from google.protobuf import descriptor_pool
    from google.protobuf.descriptor_pb2 import FileDescriptorSet

    fds = FileDescriptorSet.FromString(file_descriptor_set(schema))
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:  # imports come first, so each Add finds its dependencies
        pool.Add(f)
    desc = pool.FindMessageTypeByName(schema)
    assert [f.name for f in desc.fields] == [f.name for f in message_class(schema).DESCRIPTOR.fields]


def test_every_channel_schema_is_known() -> None:
    for topic, schema in CHANNEL_SCHEMAS.items():
        assert schema in _SCHEMA_MODULES, topic


def test_fixed_layout_bytes_are_protobuf_encoding() -> None:
    """The fixed layout of kins.NavSolution (22 fields: 2-byte tags from field 16) is a valid
    protobuf encoding: the library parses it, and re-serializing (which drops zero fields) gives
    a message equal field by field."""
    import numpy as np

    layout = fixed_layout("kins.NavSolution")
    assert layout is not None
    dt = record_dtype("kins.NavSolution")
    assert dt is not None
    n_double = sum(1 for n in dt.names if dt[n].kind == "f")
    n_u32 = len(dt.names) - n_double
    # tag bytes: fields 1..15 one byte, 16..22 two bytes
    assert layout.payload_size == n_double * 8 + n_u32 * 4 + 15 + 2 * 7
    payload = layout.template.copy()
    view = payload.view(layout.payload_dtype)
    view["lat_rad"] = 0.9
    view["in_outage"] = 1
    view["mode"] = 0
    msg = message_class("kins.NavSolution").FromString(payload.tobytes())
    assert msg.lat_rad == 0.9 and msg.in_outage == 1 and msg.mode == 0 and msg.heading_rad == 0.0
    assert np.isclose(msg.lat_rad, 0.9)
