"""bench: benchmarks of meetingtime (``meetingtime bench ...``)."""
