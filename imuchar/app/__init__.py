"""Running: several logs at once, a log's parts and channels in forked copies of the process."""
