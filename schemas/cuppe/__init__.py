"""The ``cuppe`` protobuf package."""
