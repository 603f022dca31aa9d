run_id:	x
	test_type: free_to_roll
