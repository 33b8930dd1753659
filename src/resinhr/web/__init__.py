"""The web studio (``resinhr serve``): type or record a turn, run it with live stage progress, watch
its report, browse and download past turns, and send a verified turn to a NAO.

``create_app(settings)`` is the FastAPI app; ``serve(settings)`` runs it on uvicorn. Turns run one at
a time in a worker thread through ``resinhr.pipeline`` and land in the turns directory
(``[studio] turns_dir``, default ``out/studio/<turn id>/``) and the trace database.
"""

from resinhr.web.app import create_app
from resinhr.web.server import serve
from resinhr.web.studio import Studio, StudioSettings, TurnRequest

__all__ = ["Studio", "StudioSettings", "TurnRequest", "create_app", "serve"]
