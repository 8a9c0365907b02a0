"""The project's own protobuf messages (``cuppe.v1``); generated code lands here."""
