"""The command line: exit codes, messages, signals, inspect, graph."""

import signal
import subprocess
import sys
import textwrap
import time

import pytest

from conftest import make_clip, probe, run_cli


def test_launch_runs_and_reports(clip, tmp_path):
    out = tmp_path / "o.mp4"
    r = run_cli("launch", f"decoder location={clip} ! identity ! encoder location={out}", "--stats")
    assert r.returncode == 0, r.stderr
    assert "end-to-end latency" in r.stderr and "identity0" in r.stderr and "done in" in r.stderr
    assert probe(out)["video"] == 30


def test_run_yaml_with_params(clip, tmp_path):
    pipe = tmp_path / "p.yaml"
    pipe.write_text(textwrap.dedent("""\
        params:
          input: {help: video}
          output: {help: output file}
        nodes:
          src: {type: decoder, location: "${input}"}
          enc: {type: encoder, location: "${output}", crf: 30}
        links: [src -> enc]
        """))
    out = tmp_path / "o.mp4"
    r = run_cli("run", str(pipe), f"input={clip}", f"output={out}")
    assert r.returncode == 0, r.stderr
    assert probe(out)["video"] == 30


def test_run_help_with_a_pipeline_shows_its_parameters(tmp_path):
    pipe = tmp_path / "p.yaml"
    pipe.write_text("description: Copy a clip.\nparams:\n  input: {help: the clip to copy}\n  crf: {default: 30, help: quality}\n"
                    "nodes:\n  a: {type: decoder, location: \"${input}\"}\n  b: {type: nullsink}\nlinks: [a -> b]\n")
    r = run_cli("run", str(pipe), "--help")
    assert r.returncode == 0, r.stderr
    assert "usage: streamreen run" in r.stdout
    assert "Copy a clip." in r.stdout and "input=...  the clip to copy (required)" in r.stdout and "crf=...  quality (default 30)" in r.stdout
    r = run_cli("run", "-h")
    assert r.returncode == 0 and "usage: streamreen run" in r.stdout and "required" not in r.stdout
    (tmp_path / "bad.yaml").write_text("nodes: [\n")
    r = run_cli("run", str(tmp_path / "bad.yaml"), "-h")
    assert r.returncode == 2 and "not valid YAML" in r.stderr
    r = run_cli("run", "--list", str(tmp_path))  # the broken file is named, the others still listed
    assert r.returncode == 2 and "bad.yaml:2: not valid YAML" in r.stderr and "Copy a clip." in r.stdout


def test_launch_pieces_keep_a_value_with_spaces(tmp_path):
    out = tmp_path / "my take 2!.mp4"
    r = run_cli("launch", "testsrc count=3", "!", "encoder", f"location={out}")  # as a shell passes them
    assert r.returncode == 0, r.stderr
    assert probe(out)["video"] == 3


def test_a_whole_line_in_one_argument_is_read_as_written():
    r = run_cli("launch", 'pipeline.(name="john" testsrc count=3 ( bin. ( ! queue ! identity !( queue ! nullsink )) ))')
    assert r.returncode == 0, r.stderr  # not taken for one property 'pipeline.(name' whose value holds spaces


def test_launch_pieces_keep_a_caps_filter_with_parentheses():
    r = run_cli("launch", "testsrc", "count=3", "!", "video/x-raw,format=(string)RGB", "!", "nullsink")  # as a shell passes them
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("args, message", [
    (["launch", "decodr location=x.mp4 ! nullsink"], "did you mean 'decoder'?"),
    (["launch", "decoder location=/no/such.mp4 ! nullsink"], "input file not found: /no/such.mp4"),
    (["run", "/no/such.yaml"], "pipeline file not found"),
    (["run", "p.yaml", "novalue"], "parameters are key=value"),
    (["inspect", "encodr"], "did you mean 'encoder'?"),
    (["launch", "testsrc", "--max-latency", "soon"], "expected milliseconds"),
    (["frobnicate"], "invalid choice"),
    (["run", "."], "is a folder, not a pipeline file; 'streamreen run --list .' lists the pipelines in it"),
    (["run", "--list", "p.yaml"], "--list takes a folder; p.yaml is a file (run it: streamreen run p.yaml)"),
    (["graph", "p.yaml", "-o", "missing/g.dot"], "--output folder does not exist"),
    (["launch", "testsrc ! nullsink", "--queue-size", "-1"], "argument --queue-size: expected at least 1, found -1"),
    (["launch", "testsrc ! nullsink", "--queue-size", "two"], "argument --queue-size: expected a whole number, found 'two'"),
    (["demo", "--seconds", "-1"], "argument --seconds: expected at least 1, found -1"),
    (["bench", "--live-seconds", "0"], "argument --live-seconds: expected at least 1, found 0"),
    (["bench", "--window", "0"], "argument --window: expected at least 1, found 0"),
    (["launch", "testsrc count=2 ! metasink location=m.jsonl", "--report", "m.jsonl"], "--report m.jsonl is the file node 'metasink0' writes"),
])
def test_bad_usage_exits_2_with_a_message_and_no_traceback(args, message, tmp_path):
    (tmp_path / "p.yaml").write_text("nodes:\n  a: {type: testsrc}\n  b: {type: nullsink}\nlinks: [a -> b]\n")
    r = run_cli(*args, cwd=tmp_path)
    assert r.returncode == 2
    assert message in r.stderr
    assert "Traceback" not in r.stderr


def test_node_failure_exits_1_names_node_and_frame():
    r = run_cli("launch", "testsrc count=50 ! identity error_after=12 ! nullsink")
    assert r.returncode == 1
    assert "node 'identity0' failed at frame 12" in r.stderr and "Traceback" not in r.stderr
    r = run_cli("launch", "testsrc count=50 ! identity error_after=12 ! nullsink", "-v")
    assert r.returncode == 1 and "Traceback" in r.stderr


def test_plugin_path_option(tmp_path):
    (tmp_path / "plug").mkdir()
    (tmp_path / "plug" / "inv.py").write_text(textwrap.dedent("""\
        from streamreen import Node
        class Invert(Node):
            '''Invert the image.'''
            type_name = "invert"
            def process(self, frame, pad):
                return frame.replace(image=255 - frame.image)
        def register(registry):
            registry.add(Invert)
        """))
    r = run_cli("inspect", "--plugin-path", str(tmp_path / "plug"))
    assert r.returncode == 0 and "invert" in r.stdout
    r = run_cli("launch", "testsrc count=3 ! invert ! nullsink", "--plugin-path", str(tmp_path / "plug"))
    assert r.returncode == 0, r.stderr


def test_inspect_lists_and_describes():
    r = run_cli("inspect")
    assert r.returncode == 0 and "decoder" in r.stdout and "sidebyside" in r.stdout
    r = run_cli("inspect", "encoder")
    assert r.returncode == 0
    for text in ("Pad templates:", "sink", "Properties:", "crf (int, default 20; >= 0; <= 51)", "Latency:"):
        assert text in r.stdout


@pytest.mark.parametrize("node, pads", [
    ("tee", ["sink         input   always      video/rgb24", "src_%u       output  on request  video/rgb24"]),
    ("sidebyside", ["sink_%u      input   on request  video/rgb24", "src          output  always      video/rgb24"]),
    ("nullsink", ["sink         input   always      video/rgb24"]),
])
def test_inspect_lists_pad_templates_always_or_on_request(node, pads):
    r = run_cli("inspect", node)
    assert r.returncode == 0
    listed = r.stdout.split("Pad templates:\n")[1].split("\n\n")[0].splitlines()
    assert [line.strip() for line in listed] == pads


def test_graph_writes_dot(tmp_path):
    pipe = tmp_path / "p.yaml"
    pipe.write_text("nodes:\n  a: {type: testsrc}\n  t: {type: tee}\n  b: {type: nullsink}\n  c: {type: encoder, location: o.mp4, audio: false}\n"
                    "links: [a -> t, t -> b, t -> c]\n")
    r = run_cli("graph", str(pipe), "-o", str(tmp_path / "g.dot"))
    assert r.returncode == 0, r.stderr
    dot = (tmp_path / "g.dot").read_text()
    assert dot.startswith("digraph") and '"t" -> "b"' in dot and '"t" -> "c"' in dot
    assert "location=o.mp4\\naudio=false" in dot


def test_graph_draws_groups_request_pads_and_caps_filters_of_either_form(tmp_path):
    line = "testsrc ! video/x-raw, width=320 ! tee name=t ! ( name=left queue ! s.sink_0 ) t.src_%u ! s.sink_%u sidebyside name=s ! nullsink"
    pipe = tmp_path / "p.yaml"
    pipe.write_text(textwrap.dedent("""\
        nodes:
          testsrc0: {type: testsrc}
          t: {type: tee}
          queue0: {type: queue}
          s: {type: sidebyside}
          nullsink0: {type: nullsink}
        groups:
          left: [queue0]
        links:
          - testsrc0 -> video/x-raw, width=320 -> t
          - t -> left
          - left -> s.sink_0
          - t.src_%u -> s.sink_%u
          - s -> nullsink0
        """))
    drawn = []
    for args in (["--launch", line], [str(pipe)]):
        r = run_cli("graph", *args, "-o", str(tmp_path / "g.dot"))
        assert r.returncode == 0, r.stderr
        drawn.append((tmp_path / "g.dot").read_text())
    for dot in drawn:
        assert 'subgraph "cluster_left" {' in dot and '    "queue0";' in dot
        assert '"testsrc0" -> "t" [label="320x240 @30\\nfilter video/x-raw, width=320"];' in dot
        assert '"t" -> "s" [label="320x240 @30\\nsrc_1 →\\n→ sink_1"];' in dot
        assert '"t" -> "queue0" [label="320x240 @30\\nsrc_0 →"];' in dot
    assert sorted(drawn[0].splitlines()) == sorted(drawn[1].splitlines())


@pytest.mark.parametrize("args, message", [
    ([], "needs a pipeline file or --launch DESCRIPTION"),
    (["--launch", "testsrc ! nullsink s.x"], "<launch>: column 20, 's.x': reference 's.x' stands alone"),
])
def test_graph_needs_one_valid_description(tmp_path, args, message):
    r = run_cli("graph", *args, "-o", str(tmp_path / "g.dot"))
    assert r.returncode == 2 and message in r.stderr, r.stderr


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupt_leaves_a_playable_file_and_exits_130(tmp_path, sig):
    clip = make_clip(tmp_path / "long.mp4", frames=600, audio=True)
    out = tmp_path / "o.mp4"
    proc = subprocess.Popen([sys.executable, "-m", "streamreen", "launch", f"decoder location={clip} ! identity sleep=10 ! encoder location={out}"],
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob(".*.part")) and time.monotonic() < deadline:  # the run has begun
        time.sleep(0.05)
    time.sleep(1.0)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    counts = probe(out)
    assert 0 < counts["video"] < 600 and counts["audio"] > 0
    assert not list(tmp_path.glob(".*.part"))


@pytest.mark.parametrize("delay, ignored", [(0.3, False), (0.6, False), (0.9, False), (1.2, False), (0.6, True), (1.2, True)])
def test_interrupt_while_starting_up_exits_130_at_once(tmp_path, delay, ignored):
    """``ignored``: started with SIGINT ignored, as a script's background job or ``nohup``
    starts it; the signal must not be lost while it starts (55 of 200 runs of
    benchmarks/soak.py started that way ran on until killed)."""
    clip = make_clip(tmp_path / "long.mp4", frames=300)
    ignore = (lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if ignored else None
    proc = subprocess.Popen([sys.executable, "-m", "streamreen", "launch", f"decoder location={clip} ! identity sleep=10 ! encoder location={tmp_path}/o.mp4"],
                            stderr=subprocess.PIPE, text=True, preexec_fn=ignore)
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
    assert not list(tmp_path.glob(".*.part"))
