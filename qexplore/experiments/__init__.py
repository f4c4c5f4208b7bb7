"""What is done with trained runs: reproduce, compare, validate, report, figures, videos."""
