"""litblit_client: a Python client for litblitd, the litblit render
service (standard library only). See litblit_client.client for the API and
`python3 -m litblit_client --help` for the command line."""

from .client import (API_LEVEL, ANIMATION_FORMATS, END_STATES, LAYERS,
                     ApiError, Client, Event, Job, LitblitError, __version__,
                     asset_id, frame_name)

__all__ = ["API_LEVEL", "ANIMATION_FORMATS", "END_STATES", "LAYERS",
           "ApiError", "Client", "Event", "Job", "LitblitError",
           "__version__", "asset_id", "frame_name"]
