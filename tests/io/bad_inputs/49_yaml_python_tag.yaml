run_id: !!python/object/apply:os.system ['true']
