"""Results on disk: the runner, the storage layout and its records, logged trials, export, the
observer replay and provenance.
"""
