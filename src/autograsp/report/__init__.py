"""What people look at: figures, the QA page and its review server, the Rerun export."""
