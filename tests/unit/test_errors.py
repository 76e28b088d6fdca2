"""The typed errors survive pickling (Dask sends a worker's errors back to the client) with their fields."""
import pickle

import pytest

from dr_ugv_bag import CorruptBagError, IncompleteBagError
from dr_ugv_control.controllers import ControllersFileError
from dr_ugv_control.synthesis import SynthesisError
from dr_ugv_experiments.scenario import ScenarioError


@pytest.mark.parametrize('error', [IncompleteBagError('bags/a', 'period 7 of /odom is missing'),
                                   CorruptBagError('bags/b', 'no MCAP footer')])
def test_bag_errors_pickle_with_their_path_and_reason(error):
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is type(error)
    assert (back.path, back.reason, str(back)) == (error.path, error.reason, str(error))


@pytest.mark.parametrize('error', [ScenarioError('s.yaml', 'compare.N', 'expected a list'),
                                   ControllersFileError('c.yaml', 'G1', 'not proper'),
                                   SynthesisError('loop', '', 'unstable')])
def test_input_errors_pickle_with_their_source_key_and_message(error):
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is type(error)
    assert (back.source, back.key, back.message, str(back)) == (error.source, error.key, error.message,
                                                                 str(error))
