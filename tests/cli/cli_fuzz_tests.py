#!/usr/bin/python3
"""The fuzzer's findings on restart files (issue 15, tests/fuzz/findings/README.md) through the
command, and the restart of an older sphark's output (variable-length string attributes).

    cli_fuzz_tests.py SPHARK_EXE SOURCE_DIR TEST_NAME

TEST_NAME: huge_allocation (a corrupt file on which libhdf5 asks for 1.27 TB: exit 2 and one
line naming the root group's chunk past the file's end, nothing of HDF5's after it), vlen_heap_hang (a corrupt global heap on which libhdf5 loops, and
a symbol table node emptied: exit 2 in time, naming the node), attribute_overflow (a root attribute
message whose dataspace runs past it, which libhdf5 decodes past its buffer: exit 2 naming the
message, before libhdf5 opens the file), attribute_release_crash (an attribute message of an
unknown version in a boundary group, on which libhdf5's clean-up crashes: exit 2 naming it),
dataset_read_overflow and huge_element (a dataset's layout stating less data than its elements
need: exit 2 naming it), close_crash and chunk_index_overflow (corruptions the walk does not see,
on which libhdf5 crashes or reads past a buffer: exit 2 and one line, from the child read), free_list_leak (a corrupt object header on which libhdf5
loses memory, as an [initial] file: exit 2 and one line), old_output_restarts (an output whose
string attributes are variable-length, as sphark wrote them before, restarts as the same file
with fixed-length ones does). Each test works in a fresh temporary directory and exits 1 with a
message on the first failure. Needs Debian's /usr/bin/python3 with h5py and numpy.
"""
import os
import shutil
import subprocess
import sys

import h5py

SPHARK, SRC, NAME = sys.argv[1], sys.argv[2], sys.argv[3]
FINDINGS = os.path.join(SRC, "tests", "fuzz", "findings")
SHOCK_TUBE = [os.path.join(SRC, "cases", "shock_tube_1d.toml"), "--set", "particles.count=200"]

# fail(), run() ("sphark run ARGS") and main() are cli_tests.py's: SPHARK_CLI_KEEP_GOING works here too.
import cli_tests as base  # noqa: E402
from cli_tests import fail, run  # noqa: E402


def refused_restart(tmp, finding, expected):
    """`sphark run` restarting from a copy of FINDING: exit 2 within 60 s, stderr one line holding
    each of EXPECTED, nothing of HDF5's, no output created and the file untouched."""
    path = os.path.join(tmp, finding)
    shutil.copyfile(os.path.join(FINDINGS, finding), path)
    before = open(path, "rb").read()
    try:
        code, _, err = run(SHOCK_TUBE + ["-q", "-o", "out.h5", "--restart", path], tmp, timeout=60)
    except subprocess.TimeoutExpired:
        fail("%s: sphark run --restart did not return within 60 s" % finding)
    if code != 2:
        fail("%s: exit %d (2 expected): %s" % (finding, code, err))
    lines = err.splitlines()
    if len(lines) != 1:
        fail("%s: %d lines on stderr, one expected:\n%s" % (finding, len(lines), err))
    for text in ["--restart " + path + ": ", "'" + path + "'"] + expected:
        if text not in lines[0]:
            fail("%s: message lacks %r: %s" % (finding, text, lines[0]))
    if "HDF5" in err:
        fail("%s: HDF5's own output on stderr: %s" % (finding, err))
    made = [f for f in os.listdir(tmp) if f != finding]
    if made:
        fail("%s: created %s" % (finding, made))
    if open(path, "rb").read() != before:
        fail("%s: the restart file was changed" % finding)
    print(lines[0])


def test_huge_allocation(tmp):
    # Refused by sphark's check of the root group's object header before libhdf5 opens the file
    # (libhdf5 alone asked for the chunk's 1.27 TB and lost memory on its error path).
    refused_restart(tmp, "hdf5_huge_allocation.fuzz",
                    ["the object header of '/' (at byte 96) states a chunk of 1271310319616 bytes", "past the file's end",
                     "the file is corrupt"])


def test_vlen_heap_hang(tmp):
    # The mutation also emptied a symbol table node: the walk of the object headers refuses the
    # file first (io/fuzz_finding_vlen_heap_hang checks that the heap's check still finds the heap).
    refused_restart(tmp, "hdf5_vlen_heap_hang.fuzz",
                    ["the object header of '/' (at byte 96): its group's B-tree node at byte 6144 has neither"])


def test_attribute_overflow(tmp):
    refused_restart(tmp, "hdf5_attribute_overflow.fuzz",
                    ["the object header of '/' (at byte 96): the attribute message at byte 872 states a name of 10, a datatype of 12 and "
                     "a dataspace of 16648 bytes in 56 (libhdf5 would read past it): the file is corrupt"])


def test_attribute_release_crash(tmp):
    refused_restart(tmp, "hdf5_attribute_release_crash.fuzz",
                    ["the object header of '/snapshots/000000/boundary/sides/x_max' (at byte 25168): the attribute message "
                     "at byte 32992 has version 109 (1 to 3 expected)", "the file is corrupt"])


def test_dataset_read_overflow(tmp):
    refused_restart(tmp, "hdf5_dataset_read_overflow.fuzz",
                    ["the object header of '/diagnostics/step' (at byte 5984): its layout message holds 0 bytes of compact "
                     "data for 8 elements of 8 bytes", "the file is corrupt"])


def test_huge_element(tmp):
    refused_restart(tmp, "hdf5_huge_element.fuzz",
                    ["the object header of '/snapshots/000000/pressure' (at byte 13312): its layout message states 1600 bytes "
                     "of contiguous data for 200 elements of 4194304008 bytes"])


def test_close_crash(tmp):
    """libhdf5 crashes on this file (SIGSEGV in H5A__close as it closes the file) where the walk of
    the object headers sees nothing wrong: the command's child read dies, the command answers.
    Without isolated reads: exit 139. (If a libhdf5 reads it without crashing, its own message is
    the answer: exit 2 and one line either way.)"""
    refused_restart(tmp, "hdf5_close_crash.fuzz", [])


def test_chunk_index_overflow(tmp):
    """A chunked dataset's index (B-tree) corrupted: libhdf5 reads past a buffer under ASan, and
    refuses it ('wrong B-tree signature') in a release build; exit 2 and one line."""
    refused_restart(tmp, "hdf5_chunk_index_overflow.fuzz", [])


def test_free_list_leak(tmp):
    """As an [initial] file (the fuzzer fed it to the initial-condition reader): refused in one line
    naming the key and the dataset whose object header libhdf5 lost memory on (LeakSanitizer saw
    it in-process: README of findings); the walk of the object headers refuses it before libhdf5
    loads that header."""
    finding = "hdf5_free_list_leak.fuzz"
    shutil.copyfile(os.path.join(FINDINGS, finding), os.path.join(tmp, "ics.h5"))
    with open(os.path.join(tmp, "ics.toml"), "w") as f:
        f.write('dimension = 1\n[domain]\nmin = [-0.5]\nmax = [0.5]\n[initial]\nfile = "ics.h5"\n'
                "[output]\ntimes = [0.01]\n")
    code, _, err = run(["ics.toml", "-q", "-o", "out.h5"], tmp, timeout=60)
    lines = err.splitlines()
    if code != 2 or len(lines) != 1:
        fail("%s: exit %d and %d lines (2 and one expected): %s" % (finding, code, len(lines), err))
    for text in ['ics.toml:6: initial.file = "ics.h5": ', "the object header of '/density' (at byte 4096) has version 0"]:
        if text not in lines[0]:
            fail("%s: message lacks %r: %s" % (finding, text, lines[0]))
    if "HDF5" in err or os.path.exists(os.path.join(tmp, "out.h5")):
        fail("%s: HDF5's own output on stderr, or an output made: %s" % (finding, err))
    print(lines[0])


def make_variable_length(path):
    """Rewrites every string attribute of the file variable-length (h5py's str), as sphark wrote
    them before; returns their names."""
    changed = []
    with h5py.File(path, "r+") as f:
        objects = [f]
        f.visititems(lambda name, obj: objects.append(obj))
        for obj in objects:
            for k in list(obj.attrs):
                if obj.attrs.get_id(k).get_type().get_class() != h5py.h5t.STRING:
                    continue
                v = obj.attrs[k]
                if h5py.check_string_dtype(obj.attrs.get_id(k).dtype).length is None:
                    fail("%s@%s: already variable-length in the file sphark wrote" % (obj.name, k))
                del obj.attrs[k]
                obj.attrs.create(k, v.decode(), dtype=h5py.string_dtype())
                changed.append(obj.name + "@" + k)
    return changed


def test_old_output_restarts(tmp):
    case = [os.path.join(SRC, "cases", "wall_morris_1d.toml"), "--set", "particles.count=200"]
    code, _, err = run(case + ["-q", "-o", "new.h5", "--set", "output.times=[0.01]"], tmp)
    if code != 0:
        fail("first run: exit %d: %s" % (code, err))
    shutil.copyfile(os.path.join(tmp, "new.h5"), os.path.join(tmp, "old.h5"))
    changed = make_variable_length(os.path.join(tmp, "old.h5"))
    for want in ["/@format", "/@case", "/snapshots/000001/boundary/sides/x_min@kind"]:
        if want not in changed:
            fail("test bug: no string attribute %s to rewrite (%s)" % (want, changed))
    before = open(os.path.join(tmp, "old.h5"), "rb").read()
    results = {}
    for start in ["new", "old"]:
        code, _, err = run(case + ["-q", "-o", "from_%s.h5" % start, "--restart", start + ".h5",
                                   "--set", "output.times=[0.01, 0.02]"], tmp)
        if code != 0:
            fail("restart from %s.h5: exit %d: %s" % (start, code, err))
        with h5py.File(os.path.join(tmp, "from_%s.h5" % start), "r") as f:
            g = f["snapshots"][sorted(f["snapshots"])[-1]]
            results[start] = (float(g.attrs["time"]), {k: g[k][()] for k in g if isinstance(g[k], h5py.Dataset)})
    if open(os.path.join(tmp, "old.h5"), "rb").read() != before:
        fail("old.h5 was changed by the restart")
    (t_new, new), (t_old, old) = results["new"], results["old"]
    if t_new != 0.02 or t_old != t_new or sorted(new) != sorted(old):
        fail("restarts end at t = %g and %g with %s and %s" % (t_new, t_old, sorted(new), sorted(old)))
    for k in new:
        if new[k].dtype != old[k].dtype or new[k].shape != old[k].shape or new[k].tobytes() != old[k].tobytes():
            fail("%s differs between the restarts from the two files" % k)
    print("restart from %d variable-length string attributes: bitwise the restart from fixed-length ones" % len(changed))


if __name__ == "__main__":
    base.main(globals(), "sphark-fuzz-")
