"""The streaming scheduler: order, back edges, skipped packets, errors, reset."""

from __future__ import annotations

import numpy as np
import pytest

from nodeflow.errors import NodeFailed
from nodeflow.stream import StreamRunner

from .conftest import EXECUTIONS

RUNNING_SUM = """
    nodes:
      src: {type: Counter, params: {count: 6}}
      acc:
        type: Add
        inputs:
          a: src.value
          b: {from: acc.out, back_edge: true, initial: [100.0]}
      plain:
        type: Add
        inputs: {a: src.value, b: plain.out@prev}
    outputs:
      acc: acc.out
      plain: plain.out
"""


def test_back_edge_gets_initial_value_on_first_frame_then_previous_output(load, write):
    graph = load(write(RUNNING_SUM))
    results = list(StreamRunner(graph).run())
    assert [ts for ts, _ in results] == list(range(6))
    acc = [float(out["acc"][0]) for _, out in results]
    assert acc == [100.0, 101.0, 103.0, 106.0, 110.0, 115.0]
    plain = [float(out["plain"][0]) for _, out in results]
    assert plain == [0.0, 1.0, 3.0, 6.0, 10.0, 15.0]


def test_reset_restores_back_edge_initial_values_and_node_state(load, write):
    path = write("""
        nodes:
          src: {type: Counter, params: {count: 3}}
          state: {type: Stateful, inputs: {x: src.value}}
        outputs: {n: state.n}
    """)
    runner = StreamRunner(load(path))
    frames = runner.run()
    assert [next(frames)[1]["n"] for _ in range(2)] == [1, 2]
    runner.reset()
    assert next(frames)[1]["n"] == 1
    frames.close()


def test_node_emitting_nothing_does_not_stall_the_graph(load, write):
    path = write("""
        nodes:
          src: {type: Counter, params: {count: 9}}
          sparse: {type: Every, params: {k: 3}, inputs: {x: src.value}}
          after: {type: Affine, params: {gain: 2}, inputs: {x: sparse.y}}
          side: {type: Affine, inputs: {x: src.value}}
        outputs: {after: after.y, side: side.y}
    """)
    results = list(StreamRunner(load(path)).run())
    assert len(results) == 9
    with_after = [ts for ts, out in results if "after" in out]
    assert with_after == [0, 3, 6]
    assert all("side" in out for _, out in results)


def test_two_sources_are_merged_in_timestamp_order(load, write):
    path = write("""
        nodes:
          a: {type: Ticks, params: {timestamps: [0, 2, 4, 6]}}
          b: {type: Ticks, params: {timestamps: [1, 2, 5]}}
          sum: {type: Add, inputs: {a: a.value, b: b.value}}
          sa: {type: Affine, inputs: {x: a.value}}
        outputs: {sum: sum.y, sa: sa.y}
    """.replace("sum.y", "sum.out"))
    results = list(StreamRunner(load(path)).run())
    assert [ts for ts, _ in results] == [0, 1, 2, 4, 5, 6]
    sums = {ts: float(out["sum"][0]) for ts, out in results if "sum" in out}
    assert sums == {0: 0.0, 2: 4.0, 4: 4.0, 6: 6.0}


def test_failing_node_is_reported_with_id_and_timestamp(load, write):
    path = write("""
        nodes:
          src: {type: Counter, params: {count: 10}}
          bad: {type: FailAt, params: {at: 4}, inputs: {x: src.value}}
    """)
    with pytest.raises(NodeFailed) as info:
        list(StreamRunner(load(path)).run())
    err = info.value
    assert err.node_id == "bad" and err.timestamp == 4
    assert str(err) == "node 'bad' (FailAt) failed at timestamp 4: ValueError: bad packet at 4"


def test_output_of_wrong_type_is_reported(load, write):
    path = write("""
        nodes:
          src: {type: Counter, params: {count: 2}}
          bad: {type: BadOutput, inputs: {x: src.value}}
    """)
    with pytest.raises(NodeFailed, match="output 'y' does not match its declared type: expected "
                       "dtype float64, got float32"):
        list(StreamRunner(load(path)).run())


def test_non_increasing_source_timestamps_are_an_error(load, write):
    path = write("""
        nodes:
          src: {type: Ticks, params: {timestamps: [0, 5, 5]}}
    """)
    with pytest.raises(NodeFailed, match="timestamp 5 came after 5"):
        list(StreamRunner(load(path)).run())


def test_sources_are_pulled_lazily(load, write):
    path = write("""
        nodes:
          src: {type: Ticks, params: {timestamps: [0, 1, 2, 3, 4, 5]}}
          a: {type: Affine, inputs: {x: src.value}}
    """)
    frames = StreamRunner(load(path)).run()
    next(frames), next(frames)
    assert EXECUTIONS["src"] <= 3
    frames.close()


def test_values_match_numpy(load, write):
    path = write("""
        nodes:
          src: {type: Counter, params: {count: 4, size: 3}}
          a: {type: Affine, params: {gain: 3, offset: -1}, inputs: {x: src.value}}
        outputs: {y: a.y}
    """)
    ys = np.stack([out["y"] for _, out in StreamRunner(load(path)).run()])
    np.testing.assert_array_equal(ys, np.arange(4)[:, None].repeat(3, 1) * 3.0 - 1)


LATEST = """
    nodes:
      src: {type: Counter, params: {count: 9}}
      rare: {type: Every, params: {k: 4}, inputs: {x: src.value}}
      late: {type: Ticks, params: {timestamps: [2, 6]}}
      held: {type: Add, inputs: {a: src.value, b: rare.y@latest}}
      waits: {type: Sum2, inputs: {a: src.value, b: late.value@latest}}
      init: {type: Add, inputs: {a: src.value, b: {from: late.value, latest: true, initial: [-1.0]}}}
    outputs: {held: held.out, waits: waits.out, init: init.out}
"""


def test_latest_input_holds_the_last_packet_and_waits_for_the_first(load, write):
    results = list(StreamRunner(load(write(LATEST))).run())
    held = [float(out["held"][0]) for _, out in results]
    assert held == [0, 1, 2, 3, 8, 9, 10, 11, 16]
    waits = {ts: float(out["waits"][0]) for ts, out in results if "waits" in out}
    assert waits == {2: 4, 3: 5, 4: 6, 5: 7, 6: 12, 7: 13, 8: 14}
    init = [float(out["init"][0]) for _, out in results]
    assert init == [-1, 0, 4, 5, 6, 7, 12, 13, 14]


def test_static_inputs_are_loaded_once_and_shared(load, write, tmp_path):
    from .conftest import LOADS

    LOADS.clear()
    factor = tmp_path / "factor.txt"
    factor.write_text("2.5")
    path = write(f"""
        nodes:
          src: {{type: Counter, params: {{count: 3}}}}
          a: {{type: StaticScale, static: {{factor: "{factor}"}}, inputs: {{x: src.value}}}}
          b: {{type: StaticScale, static: {{factor: "{factor}"}}, inputs: {{x: a.y}}}}
        outputs: {{y: b.y}}
    """)
    ys = [float(out["y"][0]) for _, out in StreamRunner(load(path)).run()]
    assert ys == [0.0, 6.25, 12.5] and LOADS[str(factor)] == 1


def test_missing_and_unknown_static_inputs_are_validation_errors(load, write, tmp_path):
    from nodeflow.errors import GraphInvalid

    path = write(f"""
        nodes:
          src: {{type: Counter}}
          a:
            type: StaticScale
            static: {{factor: "{tmp_path}/none.txt", fcator: x}}
            inputs: {{x: src.value}}
          b: {{type: StaticScale, inputs: {{x: src.value}}}}
    """)
    with pytest.raises(GraphInvalid) as info:
        load(path)
    text = str(info.value)
    assert "static 'factor': file not found" in text
    assert "static 'fcator': unknown static input (did you mean 'factor'?)" in text
    assert "node 'b' static 'factor': missing static input" in text
