"""Models: MDPs, factored MDPs and their exact solution (thesis Ch. 2)."""
