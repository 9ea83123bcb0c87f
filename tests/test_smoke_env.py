def test_fixtures(ros_domain, procs):
    import os
    assert os.environ["ROS_DOMAIN_ID"] == str(ros_domain)
