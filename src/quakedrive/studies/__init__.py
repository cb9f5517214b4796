"""End-to-end studies built on the library: the paper's (``quakedrive.studies.paper``)."""
