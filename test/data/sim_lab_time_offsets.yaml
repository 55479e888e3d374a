# The localizer's time offsets saved by a cold `make demo` (60 s, seed 1, free-running) at d1fb43c:
# what a lab's localizer leaves in ~time_offsets_file. replay.test starts from them, as a replay of a
# lab bag starts from the lab's file (the bag itself is too short to learn them cold: docs/replay-and-tests.md).
cameras:
  cam1: {time_offset_s: 0.0396334365, std_s: 0.00752204025, jitter_s: 0}
  cam2: {time_offset_s: 0.0453246503, std_s: 0.00750653713, jitter_s: 0.0625325174}
  cam3: {time_offset_s: -0.042720125, std_s: 0.00755993789, jitter_s: 0}
  cam4: {time_offset_s: 0.0388944746, std_s: 0.00751240014, jitter_s: 0}
