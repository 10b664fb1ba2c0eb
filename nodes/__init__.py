"""Face-capture nodes for nodeflow (one node per module), registered by entry point."""

from nodeflow.errors import report_as_message
from nodes.errors import InputError

report_as_message(InputError)
