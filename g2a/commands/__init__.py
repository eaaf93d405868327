"""Subcommands of the `g2a` CLI: thin argument parsing around functions of the package, a module per command.
A command that makes a rule's outputs is hashed with that rule kind (`g2a.provenance.RULE_SOURCES`), so an
edit to what it resolves for a job reruns that kind's jobs and no other's."""

from __future__ import annotations

from g2a.commands import eval, eval_shards, inspect, paper, plot, prepare, pseudolabel, synth, tools, train

REGISTRY = [synth.register_synth, prepare.register_prepare, inspect.register_inspect,
            pseudolabel.register_pseudolabel, train.register_train, eval.register_eval,
            eval_shards.register_eval_shards, plot.register_plot, paper.register_paper,
            tools.register_provenance, tools.register_archive, tools.register_readme]
