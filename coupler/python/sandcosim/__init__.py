"""sandcosim's Python side: the coupling-protocol codec and transport (twins of the C++ ones
in coupler/), used by the FEniCSx participant and the tests. coupler/PROTOCOL.md is the source
of truth for the wire format."""

from .protocol import (  # noqa: F401
    PROTOCOL_TAG,
    PROTOCOL_VERSION,
    MESSAGE_TYPES,
    Limits,
    Message,
    ProtocolError,
    decode,
    encode,
    fnv1a64,
)
from .mesh import (  # noqa: F401
    CouplingMesh,
    make_mesh_message,
    make_porosity_message,
    make_pressure_message,
    mesh_hash_hex,
    read_mesh_message,
    read_porosity_message,
    read_pressure_message,
)
