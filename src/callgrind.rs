//! Valgrind client requests for the bench: under `valgrind --tool=callgrind` the series
//! child counts the instructions of exactly its timed steps (start instrumentation, zero,
//! run, dump), so a per-step instruction count needs no difference of two runs and the
//! setup can run uninstrumented (`--instr-atstart=no`). Outside valgrind every request is
//! a no-op that returns its default (the magic preamble rotates `rdi` by 128 bits in all,
//! and `xchg rbx, rbx` changes nothing); on other targets the requests do nothing.
//!
//! The request numbers and the instruction sequence are those of `valgrind.h` and
//! `callgrind.h` (valgrind 3.x, amd64).

/// `VG_USERREQ_TOOL_BASE('C', 'T')`: the first callgrind request.
const CT_BASE: u64 = ((b'C' as u64) << 24) | ((b'T' as u64) << 16);
const RUNNING_ON_VALGRIND: u64 = 0x1001;
const DUMP_STATS_AT: u64 = CT_BASE + 3;
const ZERO_STATS: u64 = CT_BASE + 1;
const START_INSTRUMENTATION: u64 = CT_BASE + 4;
const STOP_INSTRUMENTATION: u64 = CT_BASE + 5;

/// One client request with up to one argument; returns `default` outside valgrind.
#[cfg(all(
    target_arch = "x86_64",
    any(target_os = "linux", target_os = "freebsd")
))]
fn request(default: u64, req: u64, arg1: u64) -> u64 {
    let args: [u64; 6] = [req, arg1, 0, 0, 0, 0];
    let mut result = default;
    // SAFETY: the sequence reads the six words at `args` (alive for the call) and writes
    // only rdx (the result); rdi is rotated by 3 + 13 + 61 + 51 = 128 bits, i.e. back to
    // its value, and is declared clobbered anyway; the flags are clobbered by `rol`.
    unsafe {
        std::arch::asm!(
            "rol rdi, 3",
            "rol rdi, 13",
            "rol rdi, 61",
            "rol rdi, 51",
            "xchg rbx, rbx",
            in("rax") args.as_ptr(),
            inout("rdx") result,
            out("rdi") _,
            options(nostack),
        );
    }
    result
}

#[cfg(not(all(
    target_arch = "x86_64",
    any(target_os = "linux", target_os = "freebsd")
)))]
fn request(default: u64, _req: u64, _arg1: u64) -> u64 {
    default
}

/// Whether the process runs under valgrind (any tool).
pub fn running_on_valgrind() -> bool {
    request(0, RUNNING_ON_VALGRIND, 0) != 0
}

/// Turn callgrind's instrumentation on and zero its counters (start of a measured part).
pub fn start() {
    request(0, START_INSTRUMENTATION, 0);
    request(0, ZERO_STATS, 0);
}

/// Dump the counters since [`start`] as a profile part named `label`, then turn the
/// instrumentation off again.
pub fn stop(label: &str) {
    let mut c: Vec<u8> = label.bytes().filter(|&b| b != 0).collect();
    c.push(0);
    request(0, DUMP_STATS_AT, c.as_ptr() as u64);
    request(0, STOP_INSTRUMENTATION, 0);
}
