"""Progress for long work: a callable taking the fraction done in [0, 1]."""
import sys


class _TextBar:
    """A one-line bar on a terminal ("spectrum [#####     ]  50%")."""

    def __init__(self, description, stream, width=30):
        self.description, self.stream, self.width, self.shown = description, stream, width, -1

    def __call__(self, fraction):
        percent = int(fraction * 100)
        if percent == self.shown:
            return
        self.shown = percent
        filled = int(fraction * self.width)
        self.stream.write(f"\r{self.description} [{'#' * filled}{' ' * (self.width - filled)}]"
                          f" {percent:3d}%")
        self.stream.flush()

    def close(self):
        if self.shown >= 0:
            self.stream.write("\n")
            self.stream.flush()


class _TqdmBar:
    def __init__(self, description):
        from tqdm import tqdm

        self.bar = tqdm(total=100, desc=description, unit="%", leave=True)

    def __call__(self, fraction):
        self.bar.update(int(fraction * 100) - self.bar.n)

    def close(self):
        self.bar.close()


def _quiet(fraction):
    pass


def progress_callable(progress, description, stream=None):
    """The callable for `progress`: None or False nothing, a callable itself, True a bar on
    stderr when it is a terminal (tqdm's when tqdm is installed), nothing otherwise. The result
    has close(), to end the bar's line."""
    if progress is None or progress is False:
        return None
    if callable(progress):
        return progress
    stream = stream or sys.stderr
    if not getattr(stream, "isatty", lambda: False)():
        return None
    try:
        return _TqdmBar(description)
    except ImportError:
        return _TextBar(description, stream)


def close(bar):
    """Ends the line of a bar progress_callable made (a caller's own callable is left alone)."""
    if isinstance(bar, (_TextBar, _TqdmBar)):
        bar.close()
