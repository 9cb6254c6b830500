"""``arm-clac sweep``: run an arm comparison over a grid of config keys, seeds and variants.

Modules, one noun each: :mod:`.spec` (the sweep file), :mod:`.tune` (the ``[tune]``
table and its random search), :mod:`.plan` (the runs and their configs), :mod:`.task`
(one run in a worker), :mod:`.backends` (local processes, Ray), :mod:`.store` (the output
folder, ``--resume``), :mod:`.table` (results.csv/parquet), :mod:`.summary` (median and
IQR per group, tuning scores), :mod:`.statistics` (paired comparisons over seeds),
:mod:`.search` (the TPE sampler), :mod:`.figures`, :mod:`.progress` and :mod:`.runner`
(the phases, from plan to tables);
for ``arm-clac report``: :mod:`.folder` (a sweep folder read back), :mod:`.report`,
:mod:`.report_figures` and :mod:`.page` (Markdown and HTML).
"""
