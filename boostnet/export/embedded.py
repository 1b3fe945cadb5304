"""Decision cost on an emulated Cortex-M4: build bare metal, run on QEMU, count instructions.

A :class:`Program` is C sources plus a *glue* translation unit that defines, for states
``k = 0..K-1`` linked into the image as constant arrays::

    int  bn_decide(int k);              /* the decision at state k (what is counted) */
    void bn_aux(int k, double out[2]);  /* two numbers per state read back, not counted */

The harness (``HARNESS_C``) calls ``bn_mark()`` before each ``bn_decide(k)`` and once after the
last; then it writes the decisions (int32) and the aux numbers (float64) to the host through
semihosting file I/O. The image is built with ``arm-none-eabi-gcc`` for ``-mcpu=cortex-m4
-mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16`` (single-precision FPU: double arithmetic is newlib's
soft float), with a two-word vector table, a reset handler that enables the FPU (CPACR) and
zeroes .bss, and a semihosting exit (``STARTUP_C``, ``LINKER_LD``).

It runs on ``qemu-system-arm -M mps2-an386`` (Cortex-M4) with ``-singlestep -d exec,nochain``:
one log line per executed instruction, streamed through a pipe into :func:`count_stream`, which
splits the count at every execution of ``bn_mark``'s first instruction. QEMU does not model
cycle timing, so the unit is *executed instructions*; the count is deterministic. The
per-decision figure is the segment between two marks minus the same segment of a *null* program
(``bn_decide`` returns 0): what remains is the decision itself, the reading of its state from the
arrays included.

No Hydra and no paths beyond the build folder that the caller gives.
"""

from __future__ import annotations

import re
import shutil
import struct
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ARCH_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16")
# -std=c99 and -ffp-contract=off: no fused multiply-add (the host builds round without one).
TARGET_CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-ffunction-sections", "-fdata-sections")
LINK_FLAGS = ("-nostartfiles", "-Wl,--gc-sections", "--specs=nano.specs", "--specs=nosys.specs")
MACHINE = "mps2-an386"
APT_PACKAGES = ("gcc-arm-none-eabi", "libnewlib-arm-none-eabi", "qemu-system-arm")
CLOCK_HZ = 168e6  # an STM32F4-class Cortex-M4
PERIOD_S = 50e-6  # one switching period at 20 kHz
OUT_FILE = "bn_out.bin"
# The host sources time themselves with clock_gettime(CLOCK_MONOTONIC), which newlib declares only
# with this feature macro; the timing functions are never called on the target (--gc-sections).
NEWLIB_CLOCK = ("_POSIX_MONOTONIC_CLOCK=200112L",)

STARTUP_C = r"""/* Bare-metal start-up for the emulated Cortex-M4 (boostnet.export.embedded). */
#include <stdint.h>
extern uint32_t __bss_start__, __bss_end__, __stack_top;
int main(void);
void bn_reset(void);
__attribute__((section(".vectors"), used)) const void *const bn_vectors[2] = {&__stack_top, (void *)bn_reset};

int bn_semihost(int op, const void *arg)
{
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void bn_exit(int code)
{
    uint32_t block[2] = {0x20026u, (uint32_t)code}; /* ADP_Stopped_ApplicationExit */
    if (code == 0)
        bn_semihost(0x18, (const void *)0x20026u); /* SYS_EXIT */
    else
        bn_semihost(0x20, block);                 /* SYS_EXIT_EXTENDED */
    for (;;) {
    }
}

/* Executed once before every counted decision: the instruction counter splits at its address. */
__attribute__((noinline)) void bn_mark(void) { __asm__ volatile("" ::: "memory"); }

void bn_reset(void)
{
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20; /* CPACR: CP10, CP11 full access (FPU on) */
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    for (volatile uint32_t *p = &__bss_start__; p < &__bss_end__; ++p)
        *p = 0;
    bn_exit(main());
}
"""

LINKER_LD = """/* One RAM region: QEMU loads the whole ELF there (mps2-an386: 4 MiB SSRAM at 0). */
MEMORY { RAM (rwx) : ORIGIN = 0x00000000, LENGTH = 4M }
SECTIONS {
  .text : { KEEP(*(.vectors)) *(.text*) *(.rodata*) } > RAM
  .ARM.exidx : { *(.ARM.exidx*) } > RAM
  .data : { *(.data*) } > RAM
  .bss (NOLOAD) : { . = ALIGN(4); __bss_start__ = .; *(.bss*) *(COMMON) . = ALIGN(4); __bss_end__ = .; } > RAM
  end = .;
  __stack_top = ORIGIN(RAM) + LENGTH(RAM);
}
"""

HARNESS_C = r"""/* The counted loop (boostnet.export.embedded): one bn_mark() before each decision. */
#include <stdint.h>
#ifndef BN_K
#error BN_K (the number of states) must be defined
#endif
void bn_mark(void);
int bn_semihost(int op, const void *arg);
int bn_decide(int k);
void bn_aux(int k, double out[2]);

static int32_t bn_dec[BN_K > 0 ? BN_K : 1];
static uint32_t bn_ticks[BN_K > 0 ? BN_K : 1];
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
static double bn_aux_out[BN_K > 0 ? 2 * BN_K : 2];

static int bn_write(int fd, const void *buf, uint32_t n)
{
    uint32_t a[3] = {(uint32_t)fd, (uint32_t)buf, n};
    return n ? bn_semihost(0x05, a) : 0; /* SYS_WRITE: bytes not written */
}

int main(void)
{
    int k;
    SYST_RVR = 0xFFFFFFu; /* SysTick on the processor clock, counting down over 24 bits */
    SYST_CVR = 0u;
    SYST_CSR = 5u;
    for (k = 0; k < BN_K; ++k) {
        bn_mark();
        uint32_t t0 = SYST_CVR;
        bn_dec[k] = bn_decide(k);
        bn_ticks[k] = (t0 - SYST_CVR) & 0xFFFFFFu;
    }
    bn_mark();
    for (k = 0; k < BN_K; ++k)
        bn_aux(k, &bn_aux_out[2 * k]);
    static const char name[] = "__OUT_FILE__";
    uint32_t o[3] = {(uint32_t)name, 5u, sizeof name - 1}; /* SYS_OPEN, mode 5 = "wb" */
    int fd = bn_semihost(0x01, o);
    if (fd < 0)
        return 3;
    int32_t k32 = BN_K;
    if (bn_write(fd, &k32, 4) || bn_write(fd, bn_dec, 4u * BN_K) || bn_write(fd, bn_ticks, 4u * BN_K) ||
        bn_write(fd, bn_aux_out, 16u * BN_K))
        return 4;
    uint32_t c[1] = {(uint32_t)fd};
    return bn_semihost(0x02, c) ? 5 : 0; /* SYS_CLOSE */
}
""".replace("__OUT_FILE__", OUT_FILE)

NULL_GLUE = """/* The null controller: the harness's own cost per decision, subtracted from every count. */
int bn_decide(int k) { (void)k; return 0; }
void bn_aux(int k, double out[2]) { (void)k; out[0] = 0.0; out[1] = 0.0; }
"""


class EmbeddedError(RuntimeError):
    """A build or an emulator run failed (the message names the command and its output)."""


# ---------------------------------------------------------------------------------------------
# The toolchain
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Toolchain:
    gcc: str
    size: str
    qemu: str
    gcc_version: str
    qemu_version: str
    one_insn_flag: tuple[str, ...]

    def describe(self) -> str:
        return f"{self.gcc_version}; {self.qemu_version} -M {MACHINE} {' '.join(self.one_insn_flag)}"


def _first_line(cmd: list[str]) -> str:
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=30, check=False)
        return (r.stdout or r.stderr).splitlines()[0].strip()
    except (OSError, subprocess.SubprocessError, IndexError):
        return "unknown"


def missing_tools() -> list[str]:
    """The executables of the toolchain that are not on PATH (newlib is checked by building)."""
    return [
        t for t in ("arm-none-eabi-gcc", "arm-none-eabi-size", "qemu-system-arm") if shutil.which(t) is None
    ]


def missing_line() -> str:
    """One line: what is missing and how to install it."""
    miss = missing_tools()
    return (
        f"the Cortex-M4 toolchain is missing ({', '.join(miss) or 'newlib'}): "
        f"apt-get install -y {' '.join(APT_PACKAGES)}"
    )


def find_toolchain() -> Toolchain | None:
    """The cross compiler and the emulator, or None when one of them is not installed."""
    if missing_tools():
        return None
    qemu = shutil.which("qemu-system-arm")
    version = _first_line([qemu, "--version"])
    m = re.search(r"version (\d+)\.(\d+)", version)
    major = (int(m.group(1)), int(m.group(2))) if m else (7, 0)
    # -singlestep was renamed in QEMU 8.1; both give one instruction per translation block.
    flag = ("-accel", "tcg,one-insn-per-tb=on") if major >= (8, 1) else ("-singlestep",)
    return Toolchain(
        gcc=shutil.which("arm-none-eabi-gcc"),
        size=shutil.which("arm-none-eabi-size"),
        qemu=qemu,
        gcc_version=_first_line([shutil.which("arm-none-eabi-gcc"), "--version"]),
        qemu_version=version,
        one_insn_flag=flag,
    )


# ---------------------------------------------------------------------------------------------
# C data
# ---------------------------------------------------------------------------------------------
def c_array(name: str, values, ctype: str = "double", per_line: int = 4) -> str:
    """``static const <ctype> name[n] = {...};`` with round-trip exact literals."""
    v = np.asarray(values).ravel()
    if ctype in ("double", "float"):
        lits = [repr(float(x)) for x in np.asarray(v, dtype=np.float64 if ctype == "double" else np.float32)]
        lits = [s if np.isfinite(float(s)) else ("INFINITY" if float(s) > 0 else "-INFINITY") for s in lits]
    elif ctype == "int64_t":
        lits = [f"INT64_C({int(x)})" for x in v]
    else:
        lits = [str(int(x)) for x in v]
    if not lits:
        lits = ["0"]
    lines = [", ".join(lits[i : i + per_line]) for i in range(0, len(lits), per_line)]
    return f"static const {ctype} {name}[{len(lits)}] = {{\n    " + ",\n    ".join(lines) + "\n};\n"


# ---------------------------------------------------------------------------------------------
# Programs: build, size, run, count
# ---------------------------------------------------------------------------------------------
@dataclass
class Program:
    """What runs on the target: ``sources`` (name -> C text) and ``glue`` (defines bn_decide and
    bn_aux for ``k`` states); ``measured`` names the sources whose code and data are the
    controller's own (sized apart from the states and the harness)."""

    name: str
    k: int
    glue: str
    sources: dict[str, str] = field(default_factory=dict)
    measured: tuple[str, ...] = ()
    defines: tuple[str, ...] = ()
    include_dirs: tuple[str, ...] = ()
    cflags: tuple[str, ...] = ()  # extra compiler flags for every file of the program


@dataclass
class Run:
    decisions: np.ndarray  # int32 (K,)
    aux: np.ndarray  # float64 (K, 2)
    segments: list[int]  # instructions: start-up .. first mark, then one per decision, then the rest
    size: dict  # text, data, bss of the ELF and of the controller's own objects
    elf: Path


def _run_cmd(cmd: list[str], cwd: Path, timeout: float = 600) -> None:
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, check=False)
    if r.returncode != 0:
        raise EmbeddedError(
            f"{' '.join(cmd)} failed ({r.returncode}): {(r.stderr or r.stdout).strip()[:2000]}"
        )


def _size(tc: Toolchain, files: list[Path], cwd: Path) -> dict:
    """text, data, bss summed over ``files`` (``size`` in Berkeley format)."""
    r = subprocess.run([tc.size, *map(str, files)], cwd=cwd, capture_output=True, text=True, check=True)
    tot = {"text": 0, "data": 0, "bss": 0}
    for line in r.stdout.splitlines()[1:]:
        parts = line.split()
        tot["text"] += int(parts[0])
        tot["data"] += int(parts[1])
        tot["bss"] += int(parts[2])
    return tot


def build(program: Program, folder: Path, tc: Toolchain) -> tuple[Path, dict]:
    """Compile and link ``program`` in ``folder`` -> (ELF path, sizes)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    files = {
        "bn_startup.c": STARTUP_C,
        "bn_harness.c": HARNESS_C,
        "bn_glue.c": program.glue,
        **program.sources,
    }
    for fname, text in files.items():
        (folder / fname).write_text(text)
    (folder / "bn.ld").write_text(LINKER_LD)
    flags = [*ARCH_FLAGS, *TARGET_CFLAGS, *program.cflags, f"-DBN_K={program.k}"]
    flags += [f"-D{d}" for d in program.defines]
    flags += [f"-I{d}" for d in (str(folder), *program.include_dirs)]
    objs = []
    for fname in files:
        if not fname.endswith(".c"):
            continue
        obj = folder / (fname[:-2] + ".o")
        _run_cmd([tc.gcc, *flags, "-c", fname, "-o", obj.name], folder)
        objs.append(obj)
    elf = folder / f"{program.name}.elf"
    _run_cmd(
        [tc.gcc, *ARCH_FLAGS, *LINK_FLAGS, "-T", "bn.ld", *(o.name for o in objs), "-o", elf.name, "-lm"],
        folder,
    )
    own = [folder / (f[:-2] + ".o") for f in program.measured]
    frame = _size(tc, [folder / "bn_startup.o", folder / "bn_harness.o"], folder)
    whole = _size(tc, [elf], folder)
    size = {
        "elf": whole,
        # the controller as linked (libm and soft-float helpers included), less start-up and harness;
        # for the long expert the glue holds its tables, and the states too
        "linked_less_harness": {key: whole[key] - frame[key] for key in whole},
        "controller_objects": _size(tc, own, folder) if own else None,
    }
    return elf, size


def symbol_address(elf: Path, name: str, tc: Toolchain) -> int:
    nm = str(Path(tc.gcc).with_name("arm-none-eabi-nm"))
    r = subprocess.run([nm, str(elf)], capture_output=True, text=True, check=True)
    for line in r.stdout.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[2] == name:
            return int(parts[0], 16) & ~1
    raise EmbeddedError(f"{elf}: no symbol {name}")


_TRACE = b"Trace "


def count_stream(stream, mark_pc: int, chunk: int = 1 << 22) -> list[int]:
    """Executed instructions from a ``-d exec,nochain`` one-instruction-per-block log, split at
    every execution of ``mark_pc``: [before the first mark, between marks..., after the last]."""
    pat = re.compile(rb"\[[0-9a-f]{8}/%08x/" % mark_pc)
    segments, cur, rest = [], 0, b""
    while True:
        data = stream.read(chunk)
        if not data:
            break
        data = rest + data
        cut = data.rfind(b"\n") + 1
        rest, data = data[cut:], data[:cut]
        pos = 0
        for m in pat.finditer(data):
            start = data.rfind(b"\n", 0, m.start()) + 1  # the marker's own line opens the next segment
            cur += data.count(_TRACE, pos, start)
            segments.append(cur)
            cur, pos = 0, start
        cur += data.count(_TRACE, pos)
    cur += rest.count(_TRACE)
    segments.append(cur)
    return segments


#: Instructions per SysTick tick under ``-icount shift=0`` (1 ns of virtual time per instruction)
#: with the mps2 boards' 25 MHz processor clock.
TICK_INSTRUCTIONS = 40
COUNTERS = ("log", "systick")


def run_elf(
    elf: Path, k: int, tc: Toolchain, counter: str = "log", timeout: float = 600
) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Run ``elf`` on the emulator -> (decisions, aux, segments).

    ``counter="log"``: every instruction, counted from the exec log as it is written (exact);
    ``"systick"``: ``-icount shift=0`` and SysTick read around each decision, in instructions
    (``TICK_INSTRUCTIONS`` per tick: +-40), for the long expert's millions of instructions."""
    if counter not in COUNTERS:
        raise ValueError(f"counter {counter!r}: expected one of {list(COUNTERS)}")
    folder = elf.parent
    out = folder / OUT_FILE
    out.unlink(missing_ok=True)
    mark = symbol_address(elf, "bn_mark", tc)
    cmd = [tc.qemu, "-M", MACHINE, "-nographic", "-monitor", "none", "-serial", "none"]
    cmd += ["-semihosting-config", "enable=on,target=native", "-kernel", elf.name]
    if counter == "log":
        cmd += [*tc.one_insn_flag, "-d", "exec,nochain"]
    else:
        cmd += ["-icount", "shift=0"]
    proc = subprocess.Popen(cmd, cwd=folder, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        if counter == "log":
            segments = count_stream(proc.stderr, mark)
        else:
            proc.stderr.read()
        rc = proc.wait(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    if rc != 0:
        raise EmbeddedError(f"{' '.join(cmd)} exited {rc} (in {folder})")
    if counter == "log" and len(segments) != k + 2:
        raise EmbeddedError(f"{elf.name}: {len(segments) - 1} marks counted, expected {k + 1}")
    raw = out.read_bytes()
    (k_out,) = struct.unpack_from("<i", raw)
    if k_out != k or len(raw) != 4 + 8 * k + 16 * k:
        raise EmbeddedError(f"{out}: {len(raw)} bytes for K = {k_out}, expected K = {k}")
    dec = np.frombuffer(raw, dtype="<i4", count=k, offset=4).copy()
    ticks = np.frombuffer(raw, dtype="<u4", count=k, offset=4 + 4 * k).astype(np.int64)
    aux = np.frombuffer(raw, dtype="<f8", count=2 * k, offset=4 + 8 * k).reshape(k, 2).copy()
    if counter == "systick":
        segments = [0, *(int(t) * TICK_INSTRUCTIONS for t in ticks), 0]
    return dec, aux, segments


def run_program(
    program: Program, folder: Path, tc: Toolchain, counter: str = "log", timeout: float = 600
) -> Run:
    elf, size = build(program, Path(folder), tc)
    dec, aux, segments = run_elf(elf, program.k, tc, counter, timeout)
    return Run(dec, aux, segments, size, elf)


HOST_MAIN_C = r"""/* The same program on the host: its decisions, and ns per decision over `reps` passes. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
int bn_decide(int k);
int main(int argc, char **argv)
{
    long reps = argc > 1 ? atol(argv[1]) : 1;
    volatile int sink = 0;
    struct timespec t0, t1;
    for (int k = 0; k < BN_K; ++k)
        printf("%d\n", bn_decide(k));
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long r = 0; r < reps; ++r)
        for (int k = 0; k < BN_K; ++k)
            sink = sink + bn_decide(k);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    /* integers only: the float32 variant's flags turn any double constant into an error */
    long long ns = (long long)(t1.tv_sec - t0.tv_sec) * 1000000000LL + (long long)(t1.tv_nsec - t0.tv_nsec);
    printf("ns %lld\n", ns);
    (void)sink;
    return 0;
}
"""


def host_run(
    program: Program, folder: Path, reps: int = 20, timeout: float = 600
) -> tuple[np.ndarray, float]:
    """``program``'s glue and sources built for this host (``$CC`` or cc, -O2, no FMA, its own
    cflags and defines): (its decisions, ns per decision over ``reps`` passes)."""
    import os
    import shlex

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    files = {"bn_glue.c": program.glue, "bn_host_main.c": HOST_MAIN_C, **program.sources}
    for fname, text in files.items():
        (folder / fname).write_text(text)
    cc = shlex.split(os.environ.get("CC") or "cc")
    flags = ["-std=c99", "-O2", "-ffp-contract=off", *program.cflags, f"-DBN_K={program.k}"]
    flags += ["-D_POSIX_C_SOURCE=199309L"] + [f"-D{d}" for d in program.defines if not d.startswith("_POSIX")]
    flags += [f"-I{d}" for d in (str(folder), *program.include_dirs)]
    srcs = [f for f in files if f.endswith(".c")]
    _run_cmd([*cc, *flags, *srcs, "-o", "bn_host", "-lm"], folder, timeout)
    r = subprocess.run(
        [str(folder / "bn_host"), str(int(reps))], capture_output=True, text=True, timeout=timeout, check=True
    )
    lines = r.stdout.split()
    dec = np.array([int(x) for x in lines[: program.k]], dtype=np.int32)
    return dec, int(lines[-1]) / (max(int(reps), 1) * program.k)


def null_overhead(k: int, folder: Path, tc: Toolchain, counter: str = "log") -> np.ndarray:
    """Instructions of each empty decision k (mark, loop, call, store; the loop's first and last
    passes differ by an instruction or two): subtracted, position by position, from every count."""
    run = run_program(Program("null", k, NULL_GLUE), Path(folder), tc, counter)
    return np.asarray(run.segments[1:-1], dtype=np.int64)


def instructions(run: Run, overhead: np.ndarray) -> np.ndarray:
    """Instructions per decision: the segments less the null program's (same K) at the same k."""
    seg = np.asarray(run.segments[1:-1], dtype=np.int64)
    if seg.shape != np.shape(overhead):
        raise EmbeddedError(f"{seg.size} decisions counted against a null run of {np.size(overhead)}")
    return seg - overhead


def summary(counts: np.ndarray, clock_hz: float = CLOCK_HZ, period_s: float = PERIOD_S) -> dict:
    """Median and worst case, and the share of one period at ``clock_hz``, one cycle per instruction."""
    c = np.asarray(counts, dtype=np.float64)
    med, worst = float(np.median(c)), float(c.max())
    return {
        "n": int(c.size),
        "median": med,
        "worst": worst,
        "min": float(c.min()),
        "mean": float(c.mean()),
        "clock_hz": clock_hz,
        "us_median_at_clock": med / clock_hz * 1e6,
        "us_worst_at_clock": worst / clock_hz * 1e6,
        "period_share_median": med / clock_hz / period_s,
        "period_share_worst": worst / clock_hz / period_s,
        "assumption": "one cycle per instruction (QEMU counts instructions, not cycles)",
    }


# ---------------------------------------------------------------------------------------------
# The controllers as programs
# ---------------------------------------------------------------------------------------------
def _states_c(states: dict[str, np.ndarray]) -> str:
    return "".join(c_array(f"BN_{name.upper()}", v) for name, v in states.items())


def network_program(
    arrays: dict,
    features: list[str],
    states: dict[str, np.ndarray],
    *,
    float32: bool = False,
    activation: str = "tansig",
    name: str | None = None,
) -> Program:
    """The exported network (the C source ``make export`` writes, :func:`c_export.generate`),
    deciding at ``states`` (feature -> array); aux = its score (double)."""
    from .c_export import generate

    source, header = generate(arrays, features, activation=activation)
    k = len(next(iter(states.values())))
    args = ", ".join(f"BN_{f.upper()}[k]" for f in features)
    glue = (
        '#include "boostnet_ann.h"\n#include <math.h>\n\n'
        + _states_c({f: states[f] for f in features})
        + f"\nint bn_decide(int k) {{ return boostnet_ann_decide({args}); }}\n"
        + f"void bn_aux(int k, double out[2]) {{ out[0] = boostnet_ann_score({args}); out[1] = 0.0; }}\n"
    )
    return Program(
        name or f"ann_{'f32' if float32 else 'f64'}_{activation}",
        k,
        glue,
        {"boostnet_ann.c": source, "boostnet_ann.h": header},
        measured=("boostnet_ann.c",),
        defines=("BOOSTNET_ANN_FLOAT32",) if float32 else (),
    )


def source_program(
    name: str,
    source: str,
    glue_body: str,
    k: int,
    states: dict[str, np.ndarray],
    defines: tuple[str, ...] = (),
) -> Program:
    """C ``source`` (its own translation unit, sized as the controller) and a glue body that reads
    the ``states`` arrays ``BN_<NAME>[k]`` (name upper-cased)."""
    glue = "#include <math.h>\n#include <stdint.h>\n\n" + _states_c(states) + "\n" + glue_body
    return Program(name, k, glue, {f"{name}.c": source}, measured=(f"{name}.c",), defines=tuple(defines))


FLOAT32_LONG = ("MPC_LONG_FLOAT32",)
# float32 all through: unsuffixed constants are float, and any promotion to double is an error.
FLOAT32_CFLAGS = ("-fsingle-precision-constant", "-Werror=double-promotion")


def long_expert_program(
    ctrl,
    vc_v,
    il_a,
    vref_v,
    g_s,
    vin_v,
    model: dict,
    t_s: float,
    mode: str = "bnb",
    float32: bool = False,
) -> Program:
    """The long-horizon expert's C search (``mpc_long.c``, included as it is) at the given states.

    Its tables come from :mod:`boostnet.controllers.mpc_long_c`'s own marshalling, once per
    distinct (load, Vin, Vref) of the states; aux = (the chosen sequence's cost, nodes).
    ``float32``: the same source built as its single-precision variant (``MPC_LONG_FLOAT32``),
    with the tables and states rounded to float32."""
    real = "float" if float32 else "double"
    from ..controllers import mpc_long_c as mlc
    from ..controllers.base import ControlContext
    from ..plant import PlantParams

    vc_v, il_a, vref_v, g_s, vin_v = (
        np.asarray(x, dtype=np.float64) for x in (vc_v, il_a, vref_v, g_s, vin_v)
    )
    k = vc_v.size
    keys = np.column_stack([g_s, vin_v, vref_v])
    uniq, group = np.unique(keys, axis=0, return_inverse=True)
    group = np.asarray(group).ravel()
    parts = [c_array("BN_VC", vc_v, real), c_array("BN_IL", il_a, real), c_array("BN_GROUP", group, "int")]
    probs = []
    for gi, (g, vin, vref) in enumerate(uniq):
        p = PlantParams.broadcast(1, model["l_h"], model["c_f"], model["rl_ohm"])
        ctx = ControlContext.at(p, np.array([g]), np.array([vin]), float(t_s))
        prob, keep = mlc.problem(ctrl, np.array([0.0]), np.array([0.0]), np.array([vref]), ctx)
        pre = f"G{gi}_"
        parts.append(c_array(pre + "START", keep["start"], "int64_t"))
        parts.append(c_array(pre + "LEN", keep["lengths"], "int64_t"))
        for nm in ("on", "table", "l_h", "c_f", "rl_ohm", "g_s", "vin_v", "vref_v", "move_w"):
            parts.append(c_array(pre + nm.upper(), keep[nm], real))
        probs.append(
            "    {"
            + f"{prob.B}, {prob.N}, {prob.rows}, {prob.has_limit}, {prob.feedforward}, {prob.t_s!r}, "
            + f"{prob.w_v!r}, {prob.w_i!r}, {prob.w_sw!r}, {prob.k_a_per_v!r}, {prob.i_bias!r}, "
            + f"{prob.i_max!r}, {prob.i_limit!r}, {pre}START, {pre}LEN, {pre}ON, {pre}TABLE, {pre}L_H, "
            + f"{pre}C_F, {pre}RL_OHM, {pre}G_S, {pre}VIN_V, {pre}VREF_V, {pre}MOVE_W}}"
        )
    glue = (
        "/* The long expert's search at linked-in states; mpc_long.c included unchanged. */\n"
        '#include "mpc_long.c"\n\n'
        + "".join(parts)
        + f"static const Problem BN_P[{len(probs)}] = {{\n"
        + ",\n".join(probs)
        + "\n};\n"
        + f"static real BN_COST[{k}];\nstatic int64_t BN_NODES[{k}];\n\n"
        + "int bn_decide(int k)\n{\n"
        + f"    int64_t idx = solve(&BN_P[BN_GROUP[k]], 0, BN_IL[k], BN_VC[k], {mlc.MODES[mode]}, &BN_COST[k], &BN_NODES[k]);\n"
        + "    return (int)(idx & 1);\n}\n\n"
        + "void bn_aux(int k, double out[2]) { out[0] = (double)BN_COST[k]; out[1] = (double)BN_NODES[k]; }\n"
    )
    return Program(
        f"mpc_long_{mode}{'_f32' if float32 else ''}",
        k,
        glue,
        {},
        defines=NEWLIB_CLOCK + (FLOAT32_LONG if float32 else ()),
        include_dirs=(str(mlc.SOURCE.parent),),
        cflags=FLOAT32_CFLAGS if float32 else (),
    )
