"""The paper: its published values (Tables 1-4 as printed, figures it quotes) and the
rules that compare jawlab's numbers with them (the Table 4 comparison, the scorecard's
computed checks).  No computation of results; imports only :mod:`jawlab.model`."""
