"""The exceptions of tdcr_sys: one base, a few kinds, each carrying its data.

In the style of python-control's ``control/exception.py``: every error this
package raises on purpose is a :class:`TdcrError`, and each kind also
derives from the built-in exception a Python user would expect
(``ValueError`` for a bad value, ``RuntimeError`` for a failed run,
``FileNotFoundError`` for a missing tool), so ``except ValueError`` keeps
working.  Like FMPy's ``FMICallException`` (``.function``, ``.status``),
the errors carry the offending name and value as attributes, so callers
need not parse the message.

The command line maps :class:`TdcrError` and ``OSError`` to exit status 2
with one line on stderr; any other exception is a bug and shows its
traceback.
"""

from __future__ import annotations

__all__ = [
    "TdcrError",
    "ParameterError",
    "UnreachableError",
    "NoEquilibriumError",
    "NonFiniteError",
    "SolverError",
    "ConvergenceError",
    "FmuError",
    "ToolNotFoundError",
    "BuildError",
    "ResultsExistError",
    "BusyError",
]


class TdcrError(Exception):
    """Base of every error tdcr_sys raises on purpose (a user error, not a bug)."""


class ParameterError(TdcrError, ValueError):
    """A parameter, signal or file entry has a value that is not allowed.

    Parameters
    ----------
    message : str
        What was wrong and what is allowed.
    name : str, optional
        The offending parameter's name (as the user spelled it).
    value : object, optional
        The offending value.
    allowed : object, optional
        What would have been accepted (a range text or the list of choices).
    """

    def __init__(self, message: str, *, name=None, value=None, allowed=None):
        super().__init__(message)
        self.name = name
        self.value = value
        self.allowed = allowed


class UnreachableError(ParameterError):
    """A target or trajectory point lies outside the robot's workspace.

    Parameters
    ----------
    message : str
        Which point, at which time, and the reach.
    name : str, optional
        The trajectory or target's name.
    value : object, optional
        The unreachable point, mm.
    allowed : object, optional
        The reach, mm.
    """


class NoEquilibriumError(ParameterError):
    """The loop has no clean equilibrium at the requested operating point.

    Parameters
    ----------
    message : str
        Why the search failed.
    diagnostics : dict, optional
        What the search reached (residuals, psi, ...), for reports.
    """

    def __init__(self, message: str, diagnostics: dict | None = None):
        super().__init__(message)
        self.diagnostics = dict(diagnostics or {})


class NonFiniteError(TdcrError, RuntimeError):
    """A block computed a non-finite output.

    Parameters
    ----------
    message : str
        The block, the signal, the value and the time.
    block : str, optional
        The block's name.
    signal : str, optional
        The signal's name.
    time : float, optional
        Simulation time, s.
    value : float, optional
        The non-finite value.
    """

    def __init__(self, message: str, *, block=None, signal=None, time=None, value=None):
        super().__init__(message)
        self.block = block
        self.signal = signal
        self.time = time
        self.value = value

    @classmethod
    def at(cls, block: str, signal: str, value, time) -> NonFiniteError:
        """The error of one block output, in the one wording every engine uses.

        Parameters
        ----------
        block : str
            The block's name.
        signal : str
            The output's label.
        value : float
            The non-finite value.
        time : float
            Simulation time, s.
        """
        return cls(
            f"block {block!r} produced a non-finite value {value} on signal "
            f"{signal!r} at t = {time:.6g} s",
            block=block,
            signal=signal,
            time=float(time),
            value=value,
        )


class SolverError(TdcrError, RuntimeError):
    """A numerical solver (ODE integrator, root finder) did not succeed.

    Parameters
    ----------
    message : str
        The solver's own message and what was being solved.
    """


class ConvergenceError(SolverError):
    """An iterative solve (the rod statics) did not reach its tolerance.

    Parameters
    ----------
    message : str
        What was solved, how far it got and the residual left.
    residual : float, optional
        Largest scaled residual at the last iterate.
    iterations : int, optional
        Newton steps taken.
    fraction : float, optional
        Fraction of the load path reached by the continuation (0 to 1).
    """

    def __init__(self, message: str, *, residual=None, iterations=None, fraction=None):
        super().__init__(message)
        self.residual = residual
        self.iterations = iterations
        self.fraction = fraction


class FmuError(TdcrError, RuntimeError):
    """An FMU could not be built, opened, validated or stepped.

    Parameters
    ----------
    message : str
        What failed (a compiler's first error line, an FMI call, ...).
    function : str, optional
        The FMI function or build step that failed.
    status : object, optional
        The FMI status or the compiler's exit status.
    path : str, optional
        The FMU or source file concerned.
    """

    def __init__(self, message: str, *, function=None, status=None, path=None):
        super().__init__(message)
        self.function = function
        self.status = status
        self.path = path


class ToolNotFoundError(TdcrError, FileNotFoundError):
    """An external program this command needs (compiler, renderer) is not installed.

    Parameters
    ----------
    message : str
        Which tool, and how to install it.
    """


class BuildError(TdcrError, RuntimeError):
    """The package's C sources did not compile into a shared library.

    Parameters
    ----------
    message : str
        The compiler, its exit status and its first lines of output.
    command : list of str, optional
        The compiler command that failed.
    status : int, optional
        The compiler's exit status.
    """

    def __init__(self, message: str, *, command=None, status=None):
        super().__init__(message)
        self.command = command
        self.status = status


class ResultsExistError(TdcrError, FileExistsError):
    """An output folder already holds results and overwriting was not asked for.

    Parameters
    ----------
    message : str
        Which folder, and the option that allows overwriting.
    """


class BusyError(TdcrError):
    """Another process is using the same output folder.

    Parameters
    ----------
    message : str
        Which folder, and what to wait for.
    """
