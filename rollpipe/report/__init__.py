"""What people read: ``<out>/report.md`` and the static HTML report.

- :func:`write_report` (:mod:`~rollpipe.report.markdown`): ``report.md`` over a batch's
  outcomes;
- :func:`write_site` (:mod:`~rollpipe.report.pages`): the HTML pages of a
  :class:`~rollpipe.report.site.Site`, the description of a whole output folder that the
  pipeline reads from disk (:mod:`rollpipe.pipeline.site`). Plain HTML with an inline
  style sheet and the figures as PNG files beside the pages: no script, nothing fetched
  from a network.
"""

from __future__ import annotations

from rollpipe.report.markdown import write_report
from rollpipe.report.pages import write_site
from rollpipe.report.site import GroupPage, RunPage, Site

__all__ = ["GroupPage", "RunPage", "Site", "write_report", "write_site"]
