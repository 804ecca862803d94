"""``lbcs-harness bench``: the speed figures (``rows``: ``run_bench`` and its rows), the
costs against robots and obstacles (``scaling``), the engine against bare ``mj_step``
and the full-length sweeps (``sweep``), where a period and a study spend their time
(``profile``, ``bench --profile``), and the controller written term by term (``plain``).
"""
