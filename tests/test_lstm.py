import pytest
import torch

from estimators.nn.lstm import repeated_input_lstm


@pytest.mark.parametrize("layers", [1, 2, 3])
def test_repeated_input_lstm_is_nn_lstm_over_the_expanded_input(layers):
    torch.manual_seed(0)
    lstm = torch.nn.LSTM(7, 5, num_layers=layers, batch_first=True).eval()
    x = torch.randn(4, 7)
    state = (torch.randn(layers, 4, 5), torch.randn(layers, 4, 5))
    with torch.inference_mode():
        expected, _ = lstm(x.unsqueeze(1).expand(4, 9, 7), state)
        got = repeated_input_lstm(lstm, x, state, 9)
    assert got.shape == (4, 9, 5)
    torch.testing.assert_close(got, expected, atol=1e-6, rtol=1e-5)


@pytest.mark.parametrize("kwargs", [dict(bidirectional=True), dict(batch_first=False),
                                    dict(bias=False), dict(proj_size=2)])
def test_repeated_input_lstm_refuses_the_lstms_it_does_not_compute(kwargs):
    lstm = torch.nn.LSTM(3, 4, **{"batch_first": True, **kwargs}).eval()
    with pytest.raises(ValueError, match="unidirectional"):
        repeated_input_lstm(lstm, torch.zeros(2, 3), (torch.zeros(1, 2, 4),) * 2, 3)


def test_repeated_input_lstm_refuses_training_mode():
    lstm = torch.nn.LSTM(3, 4, batch_first=True)  # training mode: dropout would differ
    with pytest.raises(ValueError, match="evaluation mode"):
        repeated_input_lstm(lstm, torch.zeros(2, 3), (torch.zeros(1, 2, 4),) * 2, 3)
