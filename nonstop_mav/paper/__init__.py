"""The paper's mathematics, independent of aircraft: the admissible-force geometry (G, G^+, the
null-space basis N, Lemma 1), periodic series with certified minima, the Problem 1 verifier and
the paper's own "linear" solution with its random A and attachment sets (the baseline method).
"""
