"""Face-capture nodes for nodeflow (one node per module), registered by entry point."""

from nodeflow_capture.errors import InputError

from nodeflow.errors import report_as_message

report_as_message(InputError)
