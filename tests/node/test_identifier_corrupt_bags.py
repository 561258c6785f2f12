"""identifier in-process, fed the corpus of broken bags: every request is answered with
success = false and a reason naming the bag; the node keeps serving (a good bag afterwards)."""

from __future__ import annotations

import pytest
import rclpy
from bag_corpus import MAY_READ, broken_bags, content_variants, write_run_bag
from crane_experiments import write_crane_bag
from rclpy.parameter import Parameter

from hydraulic_identification.identifier_node import IdentifierNode
from hydraulic_interfaces.srv import IdentifyMinimalModel
from hydraulic_plant_sim.core.crane_joint import CraneJointConfig


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('identifier_corpus')
    good = write_run_bag(root / 'synthetic', 'crane')
    excitation = root / 'excitation'
    write_crane_bag(excitation, CraneJointConfig(), 0.2, 0.9, 6.0)
    return excitation, {**broken_bags(good, root / 'broken'),
                        **content_variants('crane', root / 'content')}


def test_every_broken_bag_is_an_answer_naming_it_and_the_node_keeps_serving(
        ros_context, ros_executor, spin_until, bags):
    excitation, corpus = bags
    node = IdentifierNode(context=ros_context,
                          parameter_overrides=[Parameter('controller_node', value='')])
    client_node = rclpy.create_node('identifier_corpus_client', context=ros_context)
    client = client_node.create_client(IdentifyMinimalModel, '/identifier/identify')
    ros_executor.add_node(node)
    ros_executor.add_node(client_node)

    def call(path) -> IdentifyMinimalModel.Response:
        future = client.call_async(IdentifyMinimalModel.Request(bag_path=str(path)))
        assert spin_until(future.done, timeout_s=60.0), path
        return future.result()

    try:
        assert spin_until(client.service_is_ready)
        answered = 0
        for damage, path in corpus.items():
            answer = call(path)
            if damage in MAY_READ and answer.success:
                continue
            assert not answer.success, damage
            assert str(path) in answer.message, (damage, answer.message)
            answered += 1
        assert answered >= len(corpus) - len(MAY_READ)
        # Still alive and well after all of that.
        answer = call(excitation)
        assert answer.success, answer.message
        assert answer.model.gain == pytest.approx(0.0333, rel=0.05)
    finally:
        node.on_shutdown()
        for each in (node, client_node):
            ros_executor.remove_node(each)
            each.destroy_node()
