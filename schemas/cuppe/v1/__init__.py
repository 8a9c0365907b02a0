"""Generated protobuf code of the ``cuppe.v1`` messages (``python -m schemas.generate``)."""
