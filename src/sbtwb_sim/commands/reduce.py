"""``sbtwb reduce CONTROLLER --method M --order R``: reduce a controller and show the result."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from ..errors import InputError

ORDER = 20

__all__ = ["ORDER", "reduce_record", "register"]

_METHODS_HELP = "dpp, balanced, spa, schur, hankel, modal"

_OPTION_OF = {"order": "--order", "method": "--method", "band": "--band"}
"""The reduction's argument names and the options that set them (named in errors)."""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``reduce`` subcommand."""
    parser = subparsers.add_parser(
        "reduce",
        help="reduce a controller's order (DPP or a peer method) and print or save the result",
        description=(
            "Reduce CONTROLLER (a name from controllers/ or a path to a controller file) to "
            "ORDER states, unstable part included (as in Table II), with METHOD "
            f"({_METHODS_HELP}). Prints the reduced controller: order, poles, zeros, gain, "
            "transfer-function coefficients (monic denominator, for reading only), D, the "
            "unstable part kept exactly and the indices the method ranked by (Hankel singular "
            "values or dominance indices). --save writes a [state_space] controller file that "
            "controllers.load reads back. Exit code 0, 2 for bad input (an order that would "
            "split a complex pair names the nearest valid orders)."
        ),
    )
    parser.add_argument("controller", metavar="CONTROLLER", help="controller name or file path")
    parser.add_argument(
        "--method", default="dpp", metavar="M", help=f"reduction method: {_METHODS_HELP} (dpp)"
    )
    parser.add_argument(
        "--order", required=True, type=int, metavar="R", help="order of the reduced controller"
    )
    parser.add_argument(
        "--band",
        type=float,
        metavar="REL",
        help="relative band around the imaginary axis whose poles are kept with the unstable "
        "part (default: the reduction's documented default)",
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")
    parser.add_argument(
        "--save", metavar="PATH", help="write the reduced controller as a controller file (.toml)"
    )
    parser.set_defaults(run=_run)


def _check_save_path(path: str) -> Path:
    target = Path(path)
    if target.suffix != ".toml":
        raise InputError("the controller file must end in .toml", key="--save", value=path)
    if target.is_dir():
        raise InputError("is a folder, not a file", key="--save", value=path)
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise InputError("no such folder", key="--save", value=path)
    if not os.access(parent, os.W_OK) or (target.exists() and not os.access(target, os.W_OK)):
        raise InputError("cannot write there", key="--save", value=path)
    return target


def reduce_record(
    controller: str, method: str, order: int, band: float | None = None
) -> tuple[Any, dict[str, Any]]:
    """Reduce a controller file; return the result and a JSON-ready description."""
    from ..analysis.describe import describe
    from ..controllers import load_spec
    from ..reduction import reduce_detailed

    spec = load_spec(controller)
    options = {} if band is None else {"band": band}
    try:
        res = reduce_detailed(spec.system, order, method=method, **options)
    except InputError as exc:
        if exc.file is None and exc.key in _OPTION_OF:  # the library's argument is our option
            raise type(exc)(
                exc.message, key=_OPTION_OF[exc.key], value=exc.value, has_value=exc.has_value
            ) from None
        raise
    desc = describe(res.system)
    record: dict[str, Any] = {
        "controller": spec.name,
        "file": str(spec.path),
        "original_order": spec.order,
        "method": res.method,
        **desc.to_dict(),
        "n_unstable": res.n_unstable,
        "unstable_poles": list(res.unstable_poles),
        "stable_order_kept": res.stable_order_kept,
        "index_name": res.index_name,
        "indices": list(res.indices),
        "index_poles": None if res.index_poles is None else list(res.index_poles),
    }
    return res, record


def _text(record: dict[str, Any]) -> str:
    from ..formatting import fmt, fmt_complex

    def roots(values: list[Any]) -> str:
        return ", ".join(fmt_complex(z, 6) for z in values) or "none"

    lines = [
        f"{record['controller']} ({record['original_order']} states) reduced by "
        f"{record['method']} to order {record['order']}",
        f"  poles:  {roots(record['poles'])}",
        f"  zeros:  {roots(record['zeros'])}",
        f"  gain:   {fmt(record['gain'], 6)}",
        f"  D:      {fmt(record['D'], 6)}",
        "  num:    [" + ", ".join(fmt(c, 6) for c in record["num"]) + "]",
        "  den:    [" + ", ".join(fmt(c, 6) for c in record["den"]) + "]",
        f"  unstable part kept exactly ({record['n_unstable']}): {roots(record['unstable_poles'])}",
        f"  {record['index_name']} (stable part, largest first):",
    ]
    poles = record["index_poles"]
    for i, value in enumerate(record["indices"]):
        mark = "kept" if i < _kept_count(record, i) else "dropped"
        pole = f"  pole {fmt_complex(poles[i], 6)}" if poles is not None and i < len(poles) else ""
        lines.append(f"    {i + 1:2d}. {fmt(value, 6)}{pole}  ({mark})")
    return "\n".join(lines)


def _kept_count(record: dict[str, Any], i: int) -> int:
    """How many leading index entries were kept (pole-based indices count a pair once)."""
    kept = record["stable_order_kept"]
    poles = record["index_poles"]
    if poles is None:
        return kept
    count, states = 0, 0
    for p in poles:
        size = 2 if complex(p).imag != 0 else 1
        if states + size > kept:
            break
        states += size
        count += 1
    return count


def _run(args: argparse.Namespace) -> int:
    from ..formatting import dumps

    target = _check_save_path(args.save) if args.save else None
    res, record = reduce_record(args.controller, args.method, args.order, args.band)
    if target is not None:
        from ..controllers import save

        try:
            save(
                res.system,
                target,
                name=target.stem,
                description=(
                    f"{record['controller']} reduced by {record['method']} to order "
                    f"{record['order']}"
                ),
                source=f"sbtwb reduce {args.controller} --method {args.method} --order "
                f"{args.order}",
            )
        except OSError as exc:
            raise InputError(
                f"cannot write ({exc.strerror})", key="--save", value=args.save
            ) from None
        record["saved"] = str(target)
    if args.json:
        print(dumps(record))
    else:
        print(_text(record))
        if target is not None:
            print(f"  saved: {target}")
    return 0
