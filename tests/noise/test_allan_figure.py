"""report.allan_plot.allan_figure is the one Allan-deviation figure: `inertia allan --plot`
saves it, the HTML report (`predict`, `qualify --report`, `report`) embeds it as PNG. The model
overlay is the closed-form deviation of the model: white rate noise N gives N / sqrt(tau)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from inertia_cli.noise.allan import AllanResult, ChannelAllan  # noqa: E402
from inertia_cli.noise.model import NoiseModel  # noqa: E402
from inertia_cli.report import allan_plot, html  # noqa: E402

N = 1e-5  # rad/s/sqrt(Hz)


def _result() -> AllanResult:
    tau = np.array([0.1, 1.0, 10.0, 100.0])
    dev = N / np.sqrt(tau)
    k = len(tau)
    ch = ChannelAllan("rad/s", tau, dev, 0.8 * dev, 1.25 * dev, np.arange(k, 0, -1), np.zeros(k, int),
                      np.full(k, 10.0))
    return AllanResult("oadev", 0.683, 10.0, 10000, {"gyro_x": ch})


def _model_lines(fig) -> list:
    return [ln for ax in fig.axes for ln in ax.get_lines() if len(ln.get_xdata()) == 200]


def test_object_and_json_dict_give_the_same_curves_and_the_model_is_closed_form() -> None:
    res = _result()
    model = NoiseModel.from_coefficients("gyro", N=N, channels=["gyro_x"])
    figs = [allan_plot.allan_figure(res, model), allan_plot.allan_figure(res.to_dict(), model.to_dict())]
    try:
        data = []
        for fig in figs:
            (ax,) = fig.axes
            measured = [ln for ln in ax.get_lines() if ln.get_marker() == "o"]
            assert len(measured) == 1
            np.testing.assert_allclose(measured[0].get_ydata(), res.channels["gyro_x"].dev)
            (curve,) = _model_lines(fig)
            t, y = np.asarray(curve.get_xdata()), np.asarray(curve.get_ydata())
            np.testing.assert_allclose(y, N / np.sqrt(t), rtol=1e-12)
            data.append(y)
        np.testing.assert_array_equal(data[0], data[1])
    finally:
        for fig in figs:
            plt.close(fig)


def test_bounded_terms_are_drawn_dotted_above_the_fitted_curve() -> None:
    d = NoiseModel.from_coefficients("gyro", N=N, B=1e-5, channels=["gyro_x"]).to_dict()
    d["channels"]["gyro_x"]["terms"]["B"]["status"] = "upper-bound"
    fig = allan_plot.allan_figure(_result(), d)
    try:
        solid, dotted = sorted(_model_lines(fig), key=lambda ln: ln.get_linestyle() != "-")
        assert dotted.get_linestyle() == ":"
        np.testing.assert_allclose(solid.get_ydata(), N / np.sqrt(solid.get_xdata()), rtol=1e-12)
        assert np.all(np.asarray(dotted.get_ydata()) > np.asarray(solid.get_ydata()))
    finally:
        plt.close(fig)


def test_plot_file_and_html_png_both_come_from_allan_figure(tmp_path, monkeypatch) -> None:
    calls = []
    real = allan_plot.allan_figure

    def spy(*args, **kwargs):
        calls.append(args[0])
        return real(*args, **kwargs)

    monkeypatch.setattr(allan_plot, "allan_figure", spy)
    res = _result()
    allan_plot.plot_allan(res, tmp_path / "a.png")
    assert (tmp_path / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    png = html.allan_png(res.to_dict(), NoiseModel.from_coefficients("gyro", N=N, channels=["gyro_x"]).to_dict())
    assert png is not None and png[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(calls) == 2
    assert html.allan_png(None, None) is None
