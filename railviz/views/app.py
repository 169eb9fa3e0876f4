"""Dashboard entry point (minimal page until the dashboard views land)."""
import panel as pn


def build_app():
    import railviz

    res = railviz.simulate("aln668", 250.0, corrugation_amplitude=0.0)
    s = res.summary()
    return pn.Column(
        pn.pane.Markdown("# railviz\nScenario 1 (ALN668) at 250 km/h on a smooth rail:"),
        pn.pane.JSON({k: s[k] for k in ("delta_dyn", "z_sl_mm", "R_static_kN", "n_dof", "n_steps")}),
    )
