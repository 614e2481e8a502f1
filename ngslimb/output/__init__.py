"""Outputs: the files of a run, figures, ParaView series, progress, notebook display, and ``ngslimb.run``.

Writers know the data, never the other way round: importing this package registers the
writer behind ``Result.save`` (:func:`~ngslimb.output.writer.save_result`) and, in an
IPython kernel, the HTML display of scenes and results (:mod:`~ngslimb.output.display`).
"""

from ..simulation.result import Result
from .display import register_notebook_display
from .writer import save_result

Result.writer = save_result
register_notebook_display()
