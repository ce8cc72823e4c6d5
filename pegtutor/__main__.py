"""Command line: ``python -m pegtutor reproduce --out DIR [--only NAME ...] [--jobs N]
[--scheduler ADDRESS] [--native-numerics]``, ``python -m pegtutor book --out DIR [--hub-url
URL]`` and ``python -m pegtutor classroom {student,solutions,grade,export,guide} ...`` (see
docs/teaching.md)."""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m pegtutor", description="The pegtutor course's command line."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser(
        "reproduce",
        help="run the course's experiments headless and write a Markdown report",
        description="Run the course's experiments from scratch and write DIR/report.md, "
        "its figures and DIR/results.json.",
    )
    rep.add_argument(
        "--out", help="folder for report.md, figures and results.json (not needed with --list)"
    )
    rep.add_argument(
        "--only",
        action="extend",
        nargs="+",
        metavar="NAME",
        help="run only these experiments (--only a b, or --only a --only b)",
    )
    rep.add_argument("--list", action="store_true", help="list the experiments and exit")
    rep.add_argument(
        "--jobs",
        type=int,
        default=-1,
        metavar="N",
        help="worker processes for each experiment's seeds (default: every core; "
        "the numbers are the same for every N)",
    )
    rep.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the seeds on the Dask cluster whose scheduler is at ADDRESS "
        "(e.g. tcp://127.0.0.1:8786; needs pip install 'pegtutor[distributed]')",
    )
    rep.add_argument(
        "--native-numerics",
        action="store_true",
        help="use this CPU's fastest code paths of numpy and OpenBLAS; by default they are "
        "pinned to the AVX2 ones where the CPU has them, so the numbers are the README's on "
        "any such machine (pegtutor.numerics; not on a Dask cluster's own workers)",
    )
    book = sub.add_parser(
        "book",
        help="build the course as a static web site (offline)",
        description="Build the stored, executed notebooks, the README, the pages in docs/ and "
        "the package's API into a static web site, DIR/index.html (needs the [book] extra).",
    )
    book.add_argument("--out", required=True, help="folder for the site (replaced if it exists)")
    book.add_argument(
        "--hub-url",
        help="a JupyterHub with nbgitpuller: adds a JupyterHub launch button to every page",
    )
    _add_classroom(sub)
    args = parser.parse_args(argv)
    if args.command == "classroom":
        return _classroom(parser, args)

    if args.command == "book":
        from pegtutor.book import build

        try:
            result = build(args.out, hub_url=args.hub_url)
        except ValueError as err:
            parser.error(str(err))
        except RuntimeError as err:
            print(err, file=sys.stderr)
            return 1
        for line in result.warnings:
            print(line, file=sys.stderr)
        print(
            f"site written to {result.index} in {result.seconds:.0f} s "
            f"({len(result.warnings)} warnings)"
        )
        return 0

    if not args.native_numerics:  # before numpy loads here and in the worker processes
        from pegtutor.numerics import pin_numerics

        if pin_numerics() and "numpy" in sys.modules:
            print(
                "warning: numpy was loaded before reproduce could pin its code paths: this "
                "process keeps the CPU's own (its worker processes take the pinned ones)",
                file=sys.stderr,
            )
    from pegtutor.parallel import SeedFailed, check_jobs
    from pegtutor.reproduce import catalogue, check_names, prepare_out, reproduce

    if args.list:
        for name, title, _ in catalogue():
            print(f"{name:24s} {title}")
        return 0
    if args.out is None:
        rep.error("the following argument is required: --out (except with --list)")
    try:  # usage errors (unknown names, an unusable --out) are messages, not tracebacks
        check_names(args.only)
        check_jobs(args.jobs, "--jobs")
        prepare_out(args.out)
    except ValueError as err:
        rep.error(str(err))
    try:
        report = reproduce(args.out, only=args.only, n_jobs=args.jobs, scheduler=args.scheduler)
    except SeedFailed as err:  # a run raised: say which experiment and seed
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(f"report written to {report}")
    return 0


def _add_classroom(sub) -> None:
    room = sub.add_parser(
        "classroom",
        help="teach the course to a class: student edition, grading, teacher's guide",
        description="Tools for teachers (docs/teaching.md). Grading needs the extra: "
        'pip install -e ".[classroom]".',
    )
    tools = room.add_subparsers(dest="tool", required=True)
    for name, text in (
        ("student", "write every notebook as a student gets it (solutions removed)"),
        ("solutions", "write the teacher's edition (every solution in its exercise cell)"),
    ):
        p = tools.add_parser(name, help=text, description=text)
        p.add_argument("--out", required=True, help="folder for the notebooks")
        p.add_argument("--notebooks", help="folder of self-study notebooks (default: the course's)")
        p.add_argument("--checkers", nargs="+", default=[], help="files of your own checkers")
    g = tools.add_parser(
        "grade",
        help="grade a folder of submissions (one folder per student) with nbgrader",
        description="Execute and score every student's notebooks; write DIR/grades.csv, "
        "DIR/summary.csv, DIR/gradebook.csv (for a platform's gradebook import) and "
        "DIR/feedback/STUDENT/NOTEBOOK.html.",
    )
    g.add_argument("submissions", help="folder with one folder of notebooks per student")
    g.add_argument("--out", required=True, help="folder for grades.csv, summary.csv, nbgrader/")
    g.add_argument("--notebooks", help="folder of self-study notebooks (default: the course's)")
    g.add_argument("--seed", type=int, help="hidden seed of the test cases (default: random)")
    g.add_argument("--cell-timeout", type=int, default=300, help="seconds per cell (300)")
    g.add_argument("--notebook-timeout", type=int, default=1200, help="seconds per notebook (1200)")
    g.add_argument("--checkers", nargs="+", default=[], help="files of your own checkers")
    g.add_argument(
        "--sandbox",
        choices=("auto", "bwrap", "none"),
        default="auto",
        help="run each kernel in a bubblewrap sandbox: auto (when bwrap works, the default), "
        "bwrap (required), none (student code runs with your rights)",
    )
    ex = tools.add_parser(
        "export",
        help="rewrite a grading run's gradebook.csv and feedback pages (after hand grading)",
        description="Take the written answers' grades (nbgrader's formgrader, or points typed "
        "into DIR/grades.csv) and rewrite DIR/grades.csv, DIR/gradebook.csv and "
        "DIR/feedback/.",
    )
    ex.add_argument("out", help="the --out folder of a grading run")
    gd = tools.add_parser(
        "guide",
        help="rewrite the generated tables of docs/teaching.md",
        description="Rewrite the generated sections of the teacher's guide from the registry "
        "and the notebooks (and run times from a grading run's times.json).",
    )
    gd.add_argument("--guide", default=None, help="the guide (default: docs/teaching.md)")
    gd.add_argument("--times", default=None, help="times.json of a grading run (run times)")


def _classroom(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    import pegtutor.classroom as room

    try:
        if args.tool in ("student", "solutions"):
            write = {
                "student": room.write_student_edition,
                "solutions": room.write_solutions_edition,
            }[args.tool]
            paths = write(args.out, notebooks=args.notebooks, checkers=args.checkers)
            n = sum(p.suffix == ".ipynb" for p in paths)
            pages = len(paths) - n
            print(
                f"{n} notebooks written to {args.out}" + (f" (and {pages} pages)" if pages else "")
            )
        elif args.tool == "grade":
            result = room.grade_submissions(
                args.submissions,
                args.out,
                notebooks=args.notebooks,
                seed=args.seed,
                cell_timeout=args.cell_timeout,
                notebook_timeout=args.notebook_timeout,
                checkers=args.checkers,
                sandbox=args.sandbox,
            )
            print(f"grades written to {result.grades_csv} and {result.summary_csv}")
            if result.sandbox == "none":
                print(f"WARNING: {room.grading.NO_SANDBOX}", file=sys.stderr)
            else:
                print(f"sandbox: every kernel ran in {result.sandbox} (docs/teaching.md)")
            for student, sub in result.submissions.items():
                for name, why in sub.problems.items():
                    print(f"  {student}: {name or 'folder'} not graded: {why}")
            for student, seconds in result.seconds.items():
                print(f"  {student}: graded in {seconds:.1f} s")
        elif args.tool == "export":
            from pegtutor.classroom.grading import export

            for what, path in export(args.out).items():
                print(f"{what}: {path}")
        else:
            from pegtutor.classroom.guide import update_guide

            print(f"updated {update_guide(args.guide, times=args.times)}")
    except ValueError as err:
        parser.error(str(err))
    return 0


if __name__ == "__main__":
    sys.exit(main())
