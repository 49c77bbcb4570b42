from ._armopt import *  # noqa: F401,F403
from ._armopt import IntegrationError as IntegrationError

__version__: str
