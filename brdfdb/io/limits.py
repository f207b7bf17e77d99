"""What one input file may make brdfdb allocate, checked before the allocation happens.

A file's header states sizes (an RGL incidence grid, an ASTM ``NUM_POINTS``, a CSV's columns)
that the reader turns into arrays. Those sizes are hostile input: a 1.7 MB ``.bsdf`` claiming
20,000 incidences would expand to 324 million samples (about 26 GB). Every reader therefore
computes the size a file implies from its header and calls :func:`check_samples` first.

Limits (stated in README and ``docs/reliability.md``):

- at most ``max_samples`` direction pairs per measurement (:data:`DEFAULT_MAX_SAMPLES`,
  ``brdfdb ingest --max-samples`` raises it); the largest files we know are MERL's 1,458,000 bins
  and an anisotropic RGL file on the native grid (about 2 million);
- at most :data:`VALUES_PER_SAMPLE` values (sample x channel entries) per allowed sample on
  average, so that many channels cannot multiply the memory (31 spectral bands fit);
- at most :data:`MAX_CHANNELS` channels (value columns);
- a file of at most :data:`BYTES_PER_SAMPLE` bytes per allowed sample (1 GB at the default;
  never less than :data:`MIN_FILE_BYTES`), read only after its first bytes have been checked.
"""

from __future__ import annotations

from brdfdb.errors import BrdfdbError, FormatError

#: Samples (direction pairs) per measurement unless ``--max-samples`` says otherwise.
DEFAULT_MAX_SAMPLES = 4_000_000

#: Values (samples x channels) allowed per allowed sample: 4 M samples x 32 = 128 M values,
#: about 1.2 GB of float64 values and masks.
VALUES_PER_SAMPLE = 32

#: Most channels (value columns) a measurement may have: far above any spectrometer's bands
#: (1 nm steps from 300 to 2,500 nm are 2,201) and small enough that listings stay usable.
MAX_CHANNELS = 4096

#: File bytes allowed per allowed sample (a Cornell ASTM row is about 320 bytes; a CSV written
#: by brdfdb with 31 bands about 700, so a file of that kind reaches the size limit at a third
#: of the sample limit; raising --max-samples raises both).
BYTES_PER_SAMPLE = 256

#: A small --max-samples does not refuse modest files by their size (a MERL file is 35 MB).
MIN_FILE_BYTES = 64 << 20


def check_max_samples(value: object, source: str) -> int:
    """The ``max_samples`` reader option: None -> the default, else a positive whole number."""
    if value is None:
        return DEFAULT_MAX_SAMPLES
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise BrdfdbError(f"{source}: max_samples must be a positive whole number, not {value!r}")
    return value


def max_file_bytes(max_samples: int) -> int:
    """Largest file read for a sample limit (never below :data:`MIN_FILE_BYTES`)."""
    return max(max_samples * BYTES_PER_SAMPLE, MIN_FILE_BYTES)


def check_channels(n_channels: int, source: str, where: str | None) -> None:
    """Refuse more than :data:`MAX_CHANNELS` value columns (before any row is read)."""
    if n_channels > MAX_CHANNELS:
        raise FormatError(source, where, f"{n_channels:,} channel columns; at most {MAX_CHANNELS:,} "
                          "are supported")


def check_samples(n_samples: int, n_channels: int, max_samples: int, source: str,
                  where: str | None, what: str = "") -> None:
    """Refuse a measurement of ``n_samples`` x ``n_channels`` over the limits, before allocating.

    ``what`` says where the size comes from (e.g. ``"20,000 incidences x 16,200 outgoing
    directions"``) so that the message explains a number the user did not write.
    """
    why = f" ({what})" if what else ""
    if n_samples > max_samples:
        raise FormatError(source, where, f"the file implies {n_samples:,} samples{why}, over the "
                          f"limit of {max_samples:,}; pass --max-samples to raise it")
    n_values = n_samples * n_channels
    if n_values > max_samples * VALUES_PER_SAMPLE:
        raise FormatError(source, where, f"the file implies {n_values:,} values ({n_samples:,} "
                          f"samples x {n_channels:,} channels), over the limit of "
                          f"{max_samples * VALUES_PER_SAMPLE:,} ({VALUES_PER_SAMPLE} per allowed "
                          "sample); pass --max-samples to raise it")
