"""The flicker structure function of the multiscale PSD, tabulated (``noise/logpsd.py``).

:func:`~inertia_cli.noise.logpsd.flicker_structure` integrates the aliased, sample-averaged
flicker spectrum on a 2^22-point grid: about 0.8 s and ~200 MB of temporaries, for numbers
that depend on the lag alone (D(l) / B^2 is scale-free, and the segment length L only cuts the
lags at l < L). The PSD fit's segments are at most 256 samples
(:func:`~inertia_cli.noise.logpsd.default_segment_samples`), so the lags 0 .. 255 are kept here
as the exact float64 values of that integration (``float.hex``: bit for bit); a longer segment
is integrated. ``tests/noise/test_flicker_table.py`` recomputes the table and compares the
bits; ``python -m inertia_cli.noise.flicker_table`` prints a fresh one.
"""

from __future__ import annotations

__all__ = ["FLICKER_STRUCTURE_HEX", "render_table"]

#: D(l) / B^2 of sample-averaged flicker noise for lags l = 0 .. 255 (``float.hex``).
FLICKER_STRUCTURE_HEX: tuple[str, ...] = (
    "0x0.0p+0", "0x1.c3dc99033ba50p-1", "0x1.61d85aff5de38p+0", "0x1.a5f6c874c0330p+0",
    "0x1.d5887d9ba83b8p+0", "0x1.fa36414eb3ff0p+0", "0x1.0c0c089ebdef8p+1", "0x1.18a8ab7f2ec30p+1",
    "0x1.23929c8130c9cp+1", "0x1.2d3163329dbfcp+1", "0x1.35cb62355dbd4p+1", "0x1.3d92a77b6a358p+1",
    "0x1.44ac1440e7facp+1", "0x1.4b339efa232a4p+1", "0x1.513efd50acbdcp+1", "0x1.56df60dce2c9cp+1",
    "0x1.5c22a34ea1e34p+1", "0x1.61141706d4c44p+1", "0x1.65bd1bbd359e4p+1", "0x1.6a258ac4fc924p+1",
    "0x1.6e54076d2cbf8p+1", "0x1.724e3bb244414p+1", "0x1.761906c46515cp+1", "0x1.79b8a12e7279cp+1",
    "0x1.7d30b9456925ep+1", "0x1.808489c674228p+1", "0x1.83b6ec024f074p+1", "0x1.86ca66995e8dcp+1",
    "0x1.89c139880d742p+1", "0x1.8c9d68154d678p+1", "0x1.8f60c11101f84p+1", "0x1.920ce5b826c60p+1",
    "0x1.94a34f802e3b6p+1", "0x1.972554fe16274p+1", "0x1.99942e11a174ap+1", "0x1.9bf0f775ee3a0p+1",
    "0x1.9e3cb5d11e7c4p+1", "0x1.a0785858bd018p+1", "0x1.a2a4bb1ba3e68p+1", "0x1.a4c2a8ffe8240p+1",
    "0x1.a6d2dd7ff936cp+1", "0x1.a8d60630eb690p+1", "0x1.aaccc41986bc4p+1", "0x1.acb7ace118da8p+1",
    "0x1.ae974bdb4a8d4p+1", "0x1.b06c22f5fba74p+1", "0x1.b236ab8cd35e8p+1", "0x1.b3f757262e244p+1",
    "0x1.b5ae901c04bc4p+1", "0x1.b75cba33855eep+1", "0x1.b90233253cc7cp+1", "0x1.ba9f5317de2e4p+1",
    "0x1.bc346d0f02a3cp+1", "0x1.bdc1cf4f74dccp+1", "0x1.bf47c3ba02efcp+1", "0x1.c0c6901e12204p+1",
    "0x1.c23e7684a9e7ap+1", "0x1.c3afb574f085cp+1", "0x1.c51a88329c9ccp+1", "0x1.c67f26f724ca0p+1",
    "0x1.c7ddc7260c49cp+1", "0x1.c9369b7cf026cp+1", "0x1.ca89d43f99074p+1", "0x1.cbd79f6098548p+1",
    "0x1.cd2028a6a0b80p+1", "0x1.ce6399cf0a502p+1", "0x1.cfa21aada38aap+1", "0x1.d0dbd14a2d774p+1",
    "0x1.d210e1fb992d4p+1", "0x1.d3416f8157290p+1", "0x1.d46d9b1ac5a92p+1", "0x1.d595849d03c90p+1",
    "0x1.d6b94a872fe58p+1", "0x1.d7d90a154dfe8p+1", "0x1.d8f4df51d7bacp+1", "0x1.da0ce5262b5d4p+1",
    "0x1.db213569d79c4p+1", "0x1.dc31e8f0f393ap+1", "0x1.dd3f17997df5ep+1", "0x1.de48d857eda20p+1",
    "0x1.df4f4142ecae4p+1", "0x1.e052679e63ca2p+1", "0x1.e1525fe5cd7dep+1", "0x1.e24f3dd5f38dep+1",
    "0x1.e34914760ce76p+1", "0x1.e43ff6205b4e4p+1", "0x1.e533f48a3e608p+1", "0x1.e62520cbd884cp+1",
    "0x1.e7138b673acb4p+1", "0x1.e7ff444f320f4p+1", "0x1.e8e85aedaa054p+1", "0x1.e9cede29be854p+1",
    "0x1.eab2dc6d6f8a4p+1", "0x1.eb9463ab0e7acp+1", "0x1.ec73816259170p+1", "0x1.ed5042a5571eep+1",
    "0x1.ee2ab41cef064p+1", "0x1.ef02e20d45714p+1", "0x1.efd8d859dbe18p+1", "0x1.f0aca2898112ap+1",
    "0x1.f17e4bca07944p+1", "0x1.f24ddef3d4088p+1", "0x1.f31b668d37b9cp+1", "0x1.f3e6eccda7fb8p+1",
    "0x1.f4b07ba0c7360p+1", "0x1.f5781ca94f2f4p+1", "0x1.f63dd943d1a68p+1", "0x1.f701ba895e0a4p+1",
    "0x1.f7c3c9520194ep+1", "0x1.f8840e372fdd4p+1", "0x1.f942919609694p+1", "0x1.f9ff5b918d9b8p+1",
    "0x1.faba7414add10p+1", "0x1.fb73e2d44e652p+1", "0x1.fc2baf512bb0ep+1", "0x1.fce1e0d9af320p+1",
    "0x1.fd967e8bab1f4p+1", "0x1.fe498f5608204p+1", "0x1.fefb19fa5ba5ap+1", "0x1.ffab250e72184p+1",
    "0x1.002cdb7ee1d2cp+2", "0x1.00836b056f30cp+2", "0x1.00d944285e638p+2", "0x1.012e69e209720p+2",
    "0x1.0182df1a44ba2p+2", "0x1.01d6a6a6f86aep+2", "0x1.0229c34cb1a95p+2", "0x1.027c37bf30272p+2",
    "0x1.02ce06a1ec068p+2", "0x1.031f328898a4dp+2", "0x1.036fbdf7a0436p+2", "0x1.03bfab649d010p+2",
    "0x1.040efd36cb33cp+2", "0x1.045db5c7796f8p+2", "0x1.04abd7627265cp+2", "0x1.04f9644664c20p+2",
    "0x1.05465ea5454c0p+2", "0x1.0592c8a4af4fcp+2", "0x1.05dea45e3facap+2", "0x1.0629f3dfee6bcp+2",
    "0x1.0674b92c6355cp+2", "0x1.06bef63b494a1p+2", "0x1.0708acf99ce66p+2", "0x1.0751df49fa236p+2",
    "0x1.079a8f04e58b0p+2", "0x1.07e2bdf914929p+2", "0x1.082a6debb1d1fp+2", "0x1.0871a098a0869p+2",
    "0x1.08b857b2bc334p+2", "0x1.08fe94e417af2p+2", "0x1.094459ce3889ep+2", "0x1.0989a80a5200ap+2",
    "0x1.09ce81297c7c5p+2", "0x1.0a12e6b4ecbd2p+2", "0x1.0a56da2e27c07p+2", "0x1.0a9a5d0f366d0p+2",
    "0x1.0add70cad625bp+2", "0x1.0b2016cca93bbp+2", "0x1.0b625079646dfp+2", "0x1.0ba41f2efc5d4p+2",
    "0x1.0be58444d0355p+2", "0x1.0c26810bd459ap+2", "0x1.0c6716ceba6d8p+2", "0x1.0ca746d2196f6p+2",
    "0x1.0ce71254934e8p+2", "0x1.0d267a8efaa4ap+2", "0x1.0d6580b476072p+2", "0x1.0da425f2a389ap+2",
    "0x1.0de26b71b9f3ep+2", "0x1.0e205254aa349p+2", "0x1.0e5ddbb93ea2ep+2", "0x1.0e9b08b83a860p+2",
    "0x1.0ed7da657783cp+2", "0x1.0f1451d0035fap+2", "0x1.0f5070023bb6ep+2", "0x1.0f8c3601ea14ap+2",
    "0x1.0fc7a4d05e198p+2", "0x1.1002bd6a88020p+2", "0x1.103d80c911546p+2", "0x1.1077efe075f38p+2",
    "0x1.10b20ba11b6c0p+2", "0x1.10ebd4f768ac0p+2", "0x1.11254ccbdc070p+2", "0x1.115e740321a8dp+2",
    "0x1.11974b7e28652p+2", "0x1.11cfd41a36faap+2", "0x1.12080eb0ffc2fp+2", "0x1.123ffc18b4d87p+2",
    "0x1.12779d241ab80p+2", "0x1.12aef2a29b5d4p+2", "0x1.12e5fd6057e60p+2", "0x1.131cbe263ab4ep+2",
    "0x1.135335ba08280p+2", "0x1.138964de6fcffp+2", "0x1.13bf4c531c484p+2", "0x1.13f4ecd4c391ep+2",
    "0x1.142a471d361a8p+2", "0x1.145f5be36e482p+2", "0x1.14942bdb9ebb2p+2", "0x1.14c8b7b74117dp+2",
    "0x1.14fd0025238fep+2", "0x1.153105d176f32p+2", "0x1.1564c965db8d3p+2", "0x1.15984b896e884p+2",
    "0x1.15cb8ce0d6276p+2", "0x1.15fe8e0e4e871p+2", "0x1.16314fb1b53d3p+2", "0x1.1663d268957fep+2",
    "0x1.169616ce3334ep+2", "0x1.16c81d7b96877p+2", "0x1.16f9e707966ebp+2", "0x1.172b7406e3bb6p+2",
    "0x1.175cc50c131c3p+2", "0x1.178ddaa7a7ab9p+2", "0x1.17beb5681c7a0p+2", "0x1.17ef55d9eea10p+2",
    "0x1.181fbc87a65b4p+2", "0x1.184fe9f9e0a3cp+2", "0x1.187fdeb757e1ep+2", "0x1.18af9b44ed1aep+2",
    "0x1.18df2025b0372p+2", "0x1.190e6ddae8cc8p+2", "0x1.193d84e41e02bp+2", "0x1.196c65bf1efbcp+2",
    "0x1.199b10e80a5bep+2", "0x1.19c986d956560p+2", "0x1.19f7c80bd7dbdp+2", "0x1.1a25d4f6ca531p+2",
    "0x1.1a53ae0fd6733p+2", "0x1.1a8153cb19a68p+2", "0x1.1aaec69b2c9a8p+2", "0x1.1adc06f12a519p+2",
    "0x1.1b09153cb6695p+2", "0x1.1b35f1ec03e14p+2", "0x1.1b629d6bdb1abp+2", "0x1.1b8f1827a0584p+2",
    "0x1.1bbb6289597b0p+2", "0x1.1be77cf9b43eap+2", "0x1.1c1367e00bb68p+2", "0x1.1c3f23a26e49dp+2",
    "0x1.1c6ab0a5a2f4cp+2", "0x1.1c960f4d2f074p+2", "0x1.1cc13ffb5b2cap+2", "0x1.1cec431138f0cp+2",
    "0x1.1d1718eea7914p+2", "0x1.1d41c1f2594a0p+2", "0x1.1d6c3e79d7f47p+2", "0x1.1d968ee18a1e8p+2",
    "0x1.1dc0b384b778ap+2", "0x1.1deaacbd8dba2p+2", "0x1.1e147ae524e10p+2", "0x1.1e3e1e5383e6cp+2",
    "0x1.1e67975fa4d22p+2", "0x1.1e90e65f793ffp+2", "0x1.1eba0ba7ee494p+2", "0x1.1ee3078cf0e10p+2",
)


def render_table(n_lags: int = 256) -> str:
    """The assignment above, integrated afresh (``logpsd.integrate_flicker_structure``)."""
    from .logpsd import integrate_flicker_structure

    vals = [float(v).hex() for v in integrate_flicker_structure(n_lags)]
    rows = "\n".join("    " + ", ".join(f'"{v}"' for v in vals[i:i + 4]) + "," for i in range(0, len(vals), 4))
    return f"FLICKER_STRUCTURE_HEX: tuple[str, ...] = (\n{rows}\n)\n"


if __name__ == "__main__":  # pragma: no cover - the generator (run by hand; the diff is reviewed)
    print(render_table(), end="")
